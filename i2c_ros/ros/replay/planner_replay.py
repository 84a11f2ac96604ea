"""Feed a bag's states to a fresh planner and compare its commands with the recorded ones.

:func:`replay_planner` starts the planner node (``i2c_ros.ros.planner_node``, or any
command) as a child process on a private ``ROS_DOMAIN_ID`` (:mod:`i2c_ros.ros.processes`:
locked id, localhost-only discovery) with the parameters recorded in the bag's
``i2c_ros.planner_parameters`` metadata record (given to the node as a ``--params-file``
for every node, ``/**``). It publishes the recorded states on the recorded ``state``
topic, re-stamped with the current time (a planner rejects stale states) and paced like
the recording, collects the planner's ``command`` answers (matched to states by
``header.stamp``, which the planner copies from the state it answers) and compares them
with the recorded commands of the same states: count, RMS and largest absolute
difference. Before the timed replay the first recorded state is sent repeatedly until the
planner answers (its first solve); those answers are not compared.
"""
from __future__ import annotations

import importlib.util
import math
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

from i2c_ros import tasks
from i2c_ros.analysis.diagnostics import is_planner_status
from i2c_ros.analysis.recorded import (
    named_safely,
    planner_parameters,
    simulator_parameters,
    task_for_joints,
)
from i2c_ros.bag.reader import BagError, BagReader, Warn, normalize_topic, open_bag
from i2c_ros.ros.conversions import ns_to_stamp
from i2c_ros.ros.parameters import BY_NAME
from i2c_ros.ros.processes import ChildProcesses, DomainLock, private_ros_env, tail
from i2c_ros.ros.qos import best_effort, reliable
from i2c_ros.ros.replay.endpoint import RosEndpoint, check_rate, sleep_until
from i2c_ros.tasks import Task
from i2c_ros.wire import names
from i2c_ros.wire.decode import MessageError, command_from_msg, stamp_to_ns

PLANNER_MODULE = 'i2c_ros.ros.planner_node'
PLANNER_BOOT = 'import sys; from i2c_ros.ros.planner_node import main; sys.exit(main())'


@dataclass
class PlannerComparison:
    """Fresh planner commands against the recorded ones, state by state."""

    states_sent: int = 0
    warmup_states: int = 0
    fresh_commands: int = 0
    recorded_commands: int = 0
    matched: int = 0
    rms: list[float] | None = None
    rms_all: float | None = None
    max_abs: float | None = None
    unanswered_states: int = 0
    other_commands: int = 0
    task: str | None = None
    domain_id: int = 0
    parameters: dict[str, Any] = field(default_factory=dict)
    planner_exit_code: int | None = None
    fresh_solve_ms_p50: float | None = None
    wall_s: float = 0.0
    interrupted: bool = False

    def to_dict(self) -> dict[str, Any]:
        """Return the comparison as a JSON-ready dict."""
        return dict(self.__dict__)


class _Differences:
    """Running sums of squared and absolute command differences."""

    def __init__(self) -> None:
        self.n = 0
        self.sq: np.ndarray | None = None
        self.max_abs = 0.0

    def add(self, fresh: np.ndarray, recorded: np.ndarray) -> None:
        d = np.asarray(fresh, dtype=float) - np.asarray(recorded, dtype=float)
        self.sq = d * d if self.sq is None else self.sq + d * d
        self.max_abs = max(self.max_abs, float(np.max(np.abs(d))) if d.size else 0.0)
        self.n += 1


def _nest(params: dict[str, Any]) -> dict[str, Any]:
    """Turn dotted parameter names into the nested mapping of a ROS parameters file."""
    out: dict[str, Any] = {}
    for name, value in params.items():
        node = out
        parts = name.split('.')
        for part in parts[:-1]:
            nxt = node.setdefault(part, {})
            if not isinstance(nxt, dict):
                raise ValueError(f'parameter {name!r} clashes with another parameter')
            node = nxt
        node[parts[-1]] = value
    return out


def _coerce(params: dict[str, Any]) -> dict[str, Any]:
    """Give recorded values the planner's declared types where the parameter table is known.

    A double parameter recorded as ``0`` would otherwise reach the node as an integer and be
    refused at declaration. rclpy's own parameters (``use_sim_time``, the QoS overrides) are
    left to the replay.
    """
    out = {}
    for name, value in params.items():
        if names.is_ros_parameter(name):
            continue
        spec = BY_NAME.get(name)
        if (spec is not None and isinstance(spec.default, float)
                and isinstance(value, int) and not isinstance(value, bool)):
            value = float(value)
        out[name] = value
    return out


class _PlannerSession:
    """The state of one planner replay: the child process, our node and the pairing."""

    def __init__(self, task: Task | None, state_topic: str, command_topic: str) -> None:
        self.task = task
        self.state_topic = state_topic
        self.command_topic = command_topic
        self.lock = threading.Lock()
        self.fresh: OrderedDict[int, np.ndarray] = OrderedDict()
        self.recorded: OrderedDict[int, np.ndarray] = OrderedDict()
        self.sent: OrderedDict[int, int] = OrderedDict()
        self.warmup: set[int] = set()
        self.answers = 0
        self.warmup_answers = 0
        self.other_commands = 0
        self.solve_ms: list[float] = []
        self.diffs = _Differences()
        self._last_stamp = 0

    def restamp(self, msg: Any, recorded_stamp: int | None) -> int:
        """Stamp ``msg`` with now (strictly increasing) and remember which state it was."""
        with self.lock:
            now = max(time.time_ns(), self._last_stamp + 1)
            self._last_stamp = now
            msg.header.stamp = ns_to_stamp(now)
            if recorded_stamp is None:
                self.warmup.add(now)
            else:
                self.sent[now] = recorded_stamp
        return now

    def on_command(self, msg: Any) -> None:
        """Take a fresh command (subscription callback)."""
        stamp = stamp_to_ns(msg.header.stamp)
        with self.lock:
            if stamp in self.warmup:
                self.warmup_answers += 1
            elif stamp in self.sent and self.task is not None:
                self.answers += 1
                try:
                    self.fresh[stamp] = command_from_msg(self.task, msg)
                except MessageError:
                    pass
            else:
                self.other_commands += 1

    def on_diagnostics(self, msg: Any) -> None:
        """Collect the fresh planner's solve times (subscription callback)."""
        for status in msg.status:
            if not is_planner_status(str(status.name)):
                continue
            for kv in status.values:
                if kv.key == names.SOLVE_MS:
                    try:
                        value = float(kv.value)
                    except ValueError:
                        continue
                    with self.lock:
                        if len(self.solve_ms) < 100_000 and math.isfinite(value):
                            self.solve_ms.append(value)

    def record(self, recorded_stamp: int, u: np.ndarray) -> None:
        """Take a recorded command (the answer to the recorded state ``recorded_stamp``)."""
        with self.lock:
            self.recorded[recorded_stamp] = u

    def pair(self, keep: int) -> None:
        """Compare every state answered by both; forget all but ``keep`` pending entries."""
        with self.lock:
            for new_stamp in [st for st in self.fresh if self.sent.get(st) in self.recorded]:
                rec_stamp = self.sent.pop(new_stamp)
                self.diffs.add(self.fresh.pop(new_stamp), self.recorded.pop(rec_stamp))
            for table in (self.fresh, self.sent, self.recorded):
                while len(table) > keep:
                    table.popitem(last=False)

    def pending(self) -> int:
        """Return how many sent states still wait for a fresh answer."""
        with self.lock:
            return sum(1 for st in self.sent if st not in self.fresh)


def replay_planner(path: str | os.PathLike[str], rate: float = 1.0,
                   task_name: str | None = None, domain_id: int | None = None,
                   planner_command: Sequence[str] | None = None,
                   startup_timeout_s: float = 60.0, settle_s: float = 2.0,
                   warn: Warn | None = None) -> PlannerComparison:
    """Feed the bag's states to a fresh planner and compare its commands (module docstring).

    ``planner_command`` replaces the planner node (``--ros-args --params-file FILE`` is
    appended to it when parameters were recorded). Raises :class:`BagError` for a bad bag
    and ``ValueError`` when the planner cannot be started or never answers.
    """
    rate = check_rate(rate)
    say = warn or (lambda _text: None)
    reader = open_bag(path, on_warning=say)
    by_key = {normalize_topic(t): t for t in reader.topics()}
    if names.STATE_TOPIC not in by_key:
        raise BagError(f'{path}: the bag has no state topic')
    state_topic = by_key[names.STATE_TOPIC]
    command_topic = by_key.get(names.COMMAND_TOPIC, names.COMMAND_TOPIC)
    metadata = reader.read_metadata()
    params = planner_parameters(metadata)
    recorded_task = params.get(names.TASK, simulator_parameters(metadata).get(names.TASK))
    if names.TASK not in params and isinstance(recorded_task, str):
        params[names.TASK] = recorded_task
    params = _coerce(params)
    task_args = params.get('task_args', '')
    if not task_name and isinstance(recorded_task, str) and recorded_task:
        if not named_safely(recorded_task):
            raise ValueError(f'{path}: the bag names its task by an import path '
                             f'({recorded_task!r}), which is never imported from a file; '
                             f'pass --task {recorded_task} to run it')
        task_name = recorded_task
    elif task_name and task_name != recorded_task:
        task_args = ''
    if task_name:  # the planner runs the task the user named, not only the bag's
        params[names.TASK], params['task_args'] = task_name, task_args
    task = tasks.make(task_name, task_args if isinstance(task_args, str) else None) \
        if task_name else None
    if planner_command is None:
        if importlib.util.find_spec(PLANNER_MODULE) is None:
            raise ValueError(f'the planner node {PLANNER_MODULE} is not installed')
        planner_command = [sys.executable, '-c', PLANNER_BOOT]
    domain = DomainLock(domain_id)
    out = PlannerComparison(domain_id=domain.domain_id, parameters=params)
    workdir = Path(tempfile.mkdtemp(prefix='i2c_replay_'))
    cmd = list(planner_command)
    if params:
        params_file = workdir / 'parameters.yaml'
        params_file.write_text(yaml.safe_dump({'/**': {'ros__parameters': _nest(params)}}))
        cmd += ['--ros-args', '--params-file', str(params_file)]
    children = ChildProcesses(workdir, env=private_ros_env(domain.domain_id))
    proc: subprocess.Popen[bytes] | None = None
    ros: RosEndpoint | None = None
    start = time.monotonic()
    try:
        try:
            proc = children.start(cmd, 'planner', new_session=True)
        except OSError as err:
            raise ValueError(f'cannot start the planner {cmd[0]!r}: '
                             f'{err.strerror or err}') from None
        ros = RosEndpoint('i2c_bag_replay_planner', domain.domain_id)
        _run_planner_session(reader, ros, proc, children.log_path(proc), out, task,
                             state_topic, command_topic, rate, startup_timeout_s, settle_s)
    finally:
        if ros is not None:
            ros.close()
        if proc is not None:
            out.planner_exit_code = children.stop(proc)
        out.wall_s = time.monotonic() - start
        shutil.rmtree(workdir, ignore_errors=True)
        domain.release()
    return out


def check_matches(task: Task, state: JointState) -> None:
    """Refuse (``ValueError``) a task whose joints or state size differ from the bag's.

    The simulator's states carry the task's joints and then its locked joints.
    """
    recorded = list(state.name)
    joints = [*task.joint_names, *task.locked_joints]
    if sorted(recorded) != sorted(joints):
        raise ValueError(f'task {task.name!r} has the joints {joints} but the '
                         f"bag's states have {recorded}; pass the bag's task with --task")
    size = len(state.position) + len(state.velocity)
    if size != task.nx + 2 * len(task.locked_joints):
        raise ValueError(f'task {task.name!r} has {task.nx} states and '
                         f"{len(task.locked_joints)} locked joints but the bag's carry {size} "
                         'values')


def _run_planner_session(reader: BagReader, ros: RosEndpoint, proc: subprocess.Popen[bytes],
                         log_path: Path, out: PlannerComparison, task: Task | None,
                         state_topic: str, command_topic: str, rate: float,
                         startup_timeout_s: float, settle_s: float) -> None:
    """Discover the planner, warm it up, replay the states and fill ``out``."""
    node = ros.node
    first_state = None
    for m in reader.messages(topics=[state_topic]):
        first_state = deserialize_message(m.data, JointState)
        break
    if first_state is None:
        raise BagError(f'{reader.path}: the bag holds no states')
    if task is None:
        task = task_for_joints(first_state.name, actuated=False)
        if task is None:
            raise ValueError(f'no built-in task has the joints {list(first_state.name)}; '
                             'pass --task NAME')
    check_matches(task, first_state)
    out.task = task.name
    session = _PlannerSession(task, state_topic, command_topic)
    publisher = node.create_publisher(JointState, state_topic, reliable(50))
    node.create_subscription(JointState, command_topic, session.on_command,
                             best_effort(200))
    node.create_subscription(DiagnosticArray, names.DIAGNOSTICS_TOPIC, session.on_diagnostics,
                             best_effort(50))
    ros.spin_in_background()

    def alive() -> None:
        if proc.poll() is not None:
            raise ValueError(f'the planner exited with code {proc.returncode} before the '
                             f'replay ended: {tail(log_path) or "no output"}')

    deadline = time.monotonic() + startup_timeout_s
    while (publisher.get_subscription_count() == 0
           or node.count_publishers(command_topic) == 0):
        alive()
        if time.monotonic() > deadline:
            raise ValueError(f'the planner did not subscribe to {state_topic} and publish '
                             f'{command_topic} within {startup_timeout_s:g} s '
                             f'(log: {tail(log_path) or "empty"})')
        time.sleep(0.05)
    deadline = time.monotonic() + startup_timeout_s
    while session.warmup_answers == 0:
        alive()
        if time.monotonic() > deadline:
            raise ValueError('the planner never answered the first state '
                             f'(log: {tail(log_path) or "empty"})')
        session.restamp(first_state, None)
        publisher.publish(first_state)
        out.warmup_states += 1
        time.sleep(0.1)
    first_log: int | None = None
    t0 = time.monotonic()
    try:
        for m in reader.messages(topics=[state_topic, command_topic]):
            msg = deserialize_message(m.data, JointState)
            rec_stamp = stamp_to_ns(msg.header.stamp)
            if normalize_topic(m.topic) == names.COMMAND_TOPIC:
                try:
                    session.record(rec_stamp, command_from_msg(task, msg))
                    out.recorded_commands += 1
                except MessageError:
                    pass
            else:
                first_log = m.log_time if first_log is None else first_log
                sleep_until(t0 + (m.log_time - first_log) / 1e9 / rate, None)
                alive()
                session.restamp(msg, rec_stamp)
                publisher.publish(msg)
                out.states_sent += 1
            session.pair(keep=5000)
        end = time.monotonic() + settle_s
        while time.monotonic() < end and session.pending():
            time.sleep(0.05)
    except KeyboardInterrupt:
        out.interrupted = True
    session.pair(keep=0)
    with session.lock:
        out.fresh_commands = session.answers
        out.unanswered_states = max(0, out.states_sent - session.answers)
        out.other_commands = session.other_commands
        out.fresh_solve_ms_p50 = float(np.median(session.solve_ms)) if session.solve_ms \
            else None
    d = session.diffs
    out.matched = d.n
    if d.n and d.sq is not None:
        out.rms = [float(v) for v in np.sqrt(d.sq / d.n)]
        out.rms_all = float(np.sqrt(np.mean(d.sq / d.n)))
        out.max_abs = d.max_abs


__all__ = ['PLANNER_MODULE', 'PlannerComparison', 'replay_planner']
