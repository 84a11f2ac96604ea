"""Replay a bag onto ROS 2 topics, or feed its states to a fresh planner and compare.

:func:`replay_bag` republishes the recorded messages as they are (the serialised CDR bytes,
through ``Publisher.publish(bytes)``, which rclpy 7.1 sends with ``publish_raw``) with the
recorded log-time spacing divided by ``rate``. Publishers are reliable and volatile, so
every subscriber matches; before the first message it waits (at most ``wait_s``) until
every publisher has a subscriber.

:func:`replay_planner` starts the planner node (``i2c_ros.ros.planner_node``, or any
command) as a subprocess on a private ``ROS_DOMAIN_ID`` with
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and the parameters recorded in the bag's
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

import fcntl
import importlib
import importlib.util
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections import OrderedDict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from i2c_ros.bag.analyze import (
    Warn,
    planner_parameters,
    simulator_parameters,
    task_for_joints,
)
from i2c_ros.bag.reader import BagError, normalize_topic, open_bag
from i2c_ros.tasks import Task

PLANNER_MODULE = 'i2c_ros.ros.planner_node'
PLANNER_BOOT = 'import sys; from i2c_ros.ros.planner_node import main; sys.exit(main())'


def message_class(type_name: str) -> type | None:
    """Return the Python class of ``pkg/msg/Type`` (or ``pkg/Type``), ``None`` if absent."""
    parts = type_name.split('/')
    if len(parts) == 3 and parts[1] == 'msg':
        package, name = parts[0], parts[2]
    elif len(parts) == 2:
        package, name = parts
    else:
        return None
    try:
        return getattr(importlib.import_module(f'{package}.msg'), name)
    except (ImportError, AttributeError):
        return None


def _check_rate(rate: float) -> float:
    rate = float(rate)
    if not (rate > 0 and math.isfinite(rate)):
        raise ValueError(f'--rate must be a positive number, got {rate!r}')
    return rate


def _sleep_until(deadline: float, stop: threading.Event | None) -> None:
    while True:
        left = deadline - time.monotonic()
        if left <= 0 or (stop is not None and stop.is_set()):
            return
        time.sleep(min(left, 0.05))


class _Ros:
    """An rclpy context of our own (own domain, no signal handlers) and one node."""

    def __init__(self, name: str, domain_id: int | None, localhost: bool) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.signals import SignalHandlerOptions

        self.context = Context()
        saved = os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE')
        if localhost:
            os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        try:
            rclpy.init(context=self.context, domain_id=domain_id,
                       signal_handler_options=SignalHandlerOptions.NO)
        finally:
            if localhost:
                if saved is None:
                    os.environ.pop('ROS_AUTOMATIC_DISCOVERY_RANGE', None)
                else:
                    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = saved
        self.node = rclpy.create_node(name, context=self.context,
                                      start_parameter_services=False)
        self.executor: Any = None
        self._thread: threading.Thread | None = None

    def spin_in_background(self) -> None:
        """Run the node's callbacks on a daemon thread."""
        from rclpy.executors import SingleThreadedExecutor

        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        from rclpy.executors import ExternalShutdownException

        try:
            self.executor.spin()
        except (ExternalShutdownException, KeyboardInterrupt):
            pass

    def close(self) -> None:
        """Stop spinning, destroy the node and shut the context down."""
        if self.executor is not None:
            self.executor.shutdown(timeout_sec=1.0)
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        try:
            self.node.destroy_node()
        finally:
            if self.context.ok():
                self.context.try_shutdown()


def _reliable_qos(depth: int) -> Any:
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def _best_effort_qos(depth: int) -> Any:
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE)


@dataclass
class ReplayResult:
    """What :func:`replay_bag` published."""

    published: dict[str, int] = field(default_factory=dict)
    skipped_topics: dict[str, str] = field(default_factory=dict)
    loops: int = 0
    wall_s: float = 0.0
    interrupted: bool = False

    def to_dict(self) -> dict[str, Any]:
        """Return the result as a JSON-ready dict."""
        return {'published': dict(self.published), 'skipped_topics': dict(self.skipped_topics),
                'loops': self.loops, 'wall_s': self.wall_s, 'interrupted': self.interrupted}


def _select_topics(available: Sequence[str], topics: Iterable[str] | None) -> list[str]:
    if topics is None:
        return list(available)
    wanted = [normalize_topic(t) for t in topics]
    by_key = {normalize_topic(t): t for t in available}
    missing = [t for t in wanted if t not in by_key]
    if missing:
        raise ValueError(f'topics not in the bag: {", ".join(missing)}; the bag has '
                         f'{", ".join(sorted(available)) or "no topics"}')
    return [by_key[t] for t in dict.fromkeys(wanted)]


def replay_bag(path: str | os.PathLike[str], rate: float = 1.0, loop: bool = False,
               topics: Iterable[str] | None = None, wait_s: float = 2.0,
               domain_id: int | None = None, warn: Warn | None = None,
               stop: threading.Event | None = None) -> ReplayResult:
    """Republish the bag's messages with the recorded timing scaled by ``rate``.

    ``topics`` limits the replay (names with or without the leading slash); ``loop``
    repeats until ``stop`` is set or the process is interrupted. Topic names are used as
    recorded (relative names resolve in the root namespace).
    """
    rate = _check_rate(rate)
    say = warn or (lambda _text: None)
    reader = open_bag(path, on_warning=say)
    infos = reader.topics()
    selected = _select_topics(sorted(infos), topics)
    result = ReplayResult()
    ros = _Ros('i2c_bag_replay', domain_id, localhost=False)
    publishers: dict[str, Any] = {}
    try:
        for name in selected:
            info = infos[name]
            cls = message_class(info.schema_name)
            if info.message_encoding != 'cdr':
                result.skipped_topics[name] = f'message encoding {info.message_encoding!r}'
            elif cls is None:
                result.skipped_topics[name] = f'type {info.schema_name!r} is not installed'
            else:
                publishers[name] = ros.node.create_publisher(cls, name, _reliable_qos(100))
        for name, why in result.skipped_topics.items():
            say(f'not replaying {name}: {why}')
        if not publishers:
            raise ValueError('nothing to replay: no topic with an installed message type')
        deadline = time.monotonic() + max(0.0, wait_s)
        while time.monotonic() < deadline and any(
                p.get_subscription_count() == 0 for p in publishers.values()):
            if stop is not None and stop.is_set():
                break
            time.sleep(0.02)
        start = time.monotonic()
        try:
            while True:
                first: int | None = None
                loop_start = time.monotonic()
                for m in reader.messages(topics=list(publishers)):
                    if stop is not None and stop.is_set():
                        break
                    pub = publishers.get(m.topic)
                    if pub is None:
                        continue
                    if first is None:
                        first = m.log_time
                    _sleep_until(loop_start + (m.log_time - first) / 1e9 / rate, stop)
                    pub.publish(m.data if isinstance(m.data, bytes) else bytes(m.data))
                    result.published[m.topic] = result.published.get(m.topic, 0) + 1
                result.loops += 1
                if not loop or (stop is not None and stop.is_set()) or first is None:
                    break
        except KeyboardInterrupt:
            result.interrupted = True
        result.wall_s = time.monotonic() - start
        from rclpy.duration import Duration

        for pub in publishers.values():
            pub.wait_for_all_acked(Duration(seconds=1.0))
    finally:
        ros.close()
    return result


# ------------------------------------------------------------------------ planner replay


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


def _stop_process(proc: subprocess.Popen[bytes]) -> int | None:
    """Stop a child we started: SIGINT, then SIGTERM, then SIGKILL; returns its exit code."""
    for sig, wait in ((signal.SIGINT, 10.0), (signal.SIGTERM, 5.0), (signal.SIGKILL, 5.0)):
        if proc.poll() is not None:
            break
        try:
            proc.send_signal(sig)
        except ProcessLookupError:
            break
        try:
            proc.wait(timeout=wait)
        except subprocess.TimeoutExpired:
            continue
    return proc.poll()


def _tail(path: Path, lines: int = 5) -> str:
    try:
        text = path.read_text(errors='replace').strip().splitlines()
    except OSError:
        return ''
    return ' | '.join(text[-lines:])


def _coerce(params: dict[str, Any]) -> dict[str, Any]:
    """Give recorded values the planner's declared types where the parameter table is known.

    A double parameter recorded as ``0`` would otherwise reach the node as an integer and be
    refused at declaration.
    """
    try:
        from i2c_ros.ros.parameters import BY_NAME
    except ImportError:
        return dict(params)
    out = {}
    for name, value in params.items():
        spec = BY_NAME.get(name)
        if (spec is not None and isinstance(spec.default, float)
                and isinstance(value, int) and not isinstance(value, bool)):
            value = float(value)
        out[name] = value
    return out


class DomainLock:
    """An exclusive lock on a ROS domain id, shared with the ROS test fixtures.

    Lock files ``<tmp>/i2c_ros-ros-domains/<id>.lock`` (``flock``), ids 100-230: two
    replays, or a replay and a test, never pick the same private domain. An id given by
    the caller is used as it is, without a lock (the caller owns it).
    """

    DIRECTORY = Path(tempfile.gettempdir()) / 'i2c_ros-ros-domains'
    IDS = range(100, 231)

    def __init__(self, domain_id: int | None = None) -> None:
        self._handle: Any = None
        if domain_id is not None:
            self.domain_id = int(domain_id)
            return
        self.DIRECTORY.mkdir(exist_ok=True)
        current = os.environ.get('ROS_DOMAIN_ID', '')
        start = os.getpid() * 7 + time.monotonic_ns() // 1000
        candidates = [self.IDS[(start + i) % len(self.IDS)] for i in range(len(self.IDS))]
        for candidate in candidates:
            if current.isdigit() and candidate == int(current):
                continue
            handle = (self.DIRECTORY / f'{candidate}.lock').open('w')
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                handle.close()
                continue
            self.domain_id, self._handle = int(candidate), handle
            return
        raise ValueError('no free private ROS domain id in 100-230')

    def release(self) -> None:
        """Release the lock."""
        if self._handle is not None:
            fcntl.flock(self._handle, fcntl.LOCK_UN)
            self._handle.close()
            self._handle = None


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
        from i2c_ros.ros.conversions import ns_to_stamp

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
        from i2c_ros.ros.conversions import MessageError, command_from_msg, stamp_to_ns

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
            if not str(status.name).endswith('i2c_planner'):
                continue
            for kv in status.values:
                if kv.key == 'solve_ms':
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
    from i2c_ros import tasks

    rate = _check_rate(rate)
    say = warn or (lambda _text: None)
    reader = open_bag(path, on_warning=say)
    by_key = {normalize_topic(t): t for t in reader.topics()}
    if 'state' not in by_key:
        raise BagError(f'{path}: the bag has no state topic')
    state_topic, command_topic = by_key['state'], by_key.get('command', 'command')
    metadata = reader.read_metadata()
    params = planner_parameters(metadata)
    recorded_task = params.get('task', simulator_parameters(metadata).get('task'))
    if 'task' not in params and isinstance(recorded_task, str):
        params['task'] = recorded_task
    params = _coerce(params)
    task = tasks.make(task_name or recorded_task) if (
        task_name or recorded_task in tasks.BUILTIN) else None
    if planner_command is None:
        if importlib.util.find_spec(PLANNER_MODULE) is None:
            raise ValueError(f'the planner node {PLANNER_MODULE} is not installed')
        planner_command = [sys.executable, '-c', PLANNER_BOOT]
    domain = DomainLock(domain_id)
    out = PlannerComparison(domain_id=domain.domain_id, parameters=params)
    workdir = Path(tempfile.mkdtemp(prefix='i2c_replay_'))
    log_path = workdir / 'planner.log'
    cmd = list(planner_command)
    if params:
        import yaml

        params_file = workdir / 'parameters.yaml'
        params_file.write_text(yaml.safe_dump({'/**': {'ros__parameters': _nest(params)}}))
        cmd += ['--ros-args', '--params-file', str(params_file)]
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain.domain_id),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    env.pop('ROS_STATIC_PEERS', None)
    proc: subprocess.Popen[bytes] | None = None
    ros: _Ros | None = None
    start = time.monotonic()
    try:
        try:
            with log_path.open('wb') as log:
                proc = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT,
                                        stdin=subprocess.DEVNULL, start_new_session=True)
        except OSError as err:
            raise ValueError(f'cannot start the planner {cmd[0]!r}: '
                             f'{err.strerror or err}') from None
        ros = _Ros('i2c_bag_replay_planner', domain.domain_id, localhost=True)
        _run_planner_session(reader, ros, proc, log_path, out, task, state_topic,
                             command_topic, rate, startup_timeout_s, settle_s)
    finally:
        if ros is not None:
            ros.close()
        if proc is not None:
            out.planner_exit_code = _stop_process(proc)
        out.wall_s = time.monotonic() - start
        shutil.rmtree(workdir, ignore_errors=True)
        domain.release()
    return out


def _run_planner_session(reader: Any, ros: _Ros, proc: subprocess.Popen[bytes],
                         log_path: Path, out: PlannerComparison, task: Task | None,
                         state_topic: str, command_topic: str, rate: float,
                         startup_timeout_s: float, settle_s: float) -> None:
    """Discover the planner, warm it up, replay the states and fill ``out``."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    from i2c_ros.ros.conversions import MessageError, command_from_msg, stamp_to_ns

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
    out.task = task.name
    session = _PlannerSession(task, state_topic, command_topic)
    publisher = node.create_publisher(JointState, state_topic, _reliable_qos(50))
    node.create_subscription(JointState, command_topic, session.on_command,
                             _best_effort_qos(200))
    node.create_subscription(DiagnosticArray, '/diagnostics', session.on_diagnostics,
                             _best_effort_qos(50))
    ros.spin_in_background()

    def alive() -> None:
        if proc.poll() is not None:
            raise ValueError(f'the planner exited with code {proc.returncode} before the '
                             f'replay ended: {_tail(log_path) or "no output"}')

    deadline = time.monotonic() + startup_timeout_s
    while (publisher.get_subscription_count() == 0
           or node.count_publishers(command_topic) == 0):
        alive()
        if time.monotonic() > deadline:
            raise ValueError(f'the planner did not subscribe to {state_topic} and publish '
                             f'{command_topic} within {startup_timeout_s:g} s '
                             f'(log: {_tail(log_path) or "empty"})')
        time.sleep(0.05)
    deadline = time.monotonic() + startup_timeout_s
    while session.warmup_answers == 0:
        alive()
        if time.monotonic() > deadline:
            raise ValueError('the planner never answered the first state '
                             f'(log: {_tail(log_path) or "empty"})')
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
            if normalize_topic(m.topic) == 'command':
                try:
                    session.record(rec_stamp, command_from_msg(task, msg))
                    out.recorded_commands += 1
                except MessageError:
                    pass
            else:
                first_log = m.log_time if first_log is None else first_log
                _sleep_until(t0 + (m.log_time - first_log) / 1e9 / rate, None)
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


__all__ = ['DomainLock', 'PlannerComparison', 'ReplayResult', 'message_class', 'replay_bag',
           'replay_planner']
