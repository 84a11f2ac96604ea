"""One pass over a bag: each message decoded once and handed to the tracks that want it.

The one reader of states, commands and statuses out of a bag, for the analysis
(:mod:`i2c_ros.analysis.analyze`) and the reliability harness (:mod:`.scan`). Messages
come in log-time order; a topic's role (``state``, ``command``, ...) is its name without
leading slashes, or the role it stands for in the recorded simulator parameter
``topic_names``. The task and the plant time come from :class:`~.run_task.RunTask`, the
records and times handed to the tracks are those of :mod:`.track`; messages are read with
:mod:`i2c_ros.wire.decode`.

A message that cannot be read is skipped with a warning (the first three per topic, then
a count at :meth:`BagPass.finish`). A command that fails its checks (names, length, a
non-finite value) is no :class:`Command` but a rejected one, with its efforts as recorded
where they can be read. A plan is handed undecoded (:class:`Plan`): its points are
decoded only by a track that keeps it. A recorded goal (``goal_pose``, ``goal_joints``) is
read with :mod:`i2c_ros.planner.goal_messages`; one that is no goal is handed on as
``None`` (the planner refuses such messages, and a fuzzed run has many).
"""
from __future__ import annotations

import math
import os
from collections.abc import Callable, Iterable
from functools import partial
from typing import Any

import numpy as np

from i2c_ros.analysis.recorded import Metadata, simulator_parameters
from i2c_ros.analysis.run_task import RunTask
from i2c_ros.analysis.topic_track import TopicTrack
from i2c_ros.analysis.track import Command, Plan, State, Status, Track, is_planner_status
from i2c_ros.bag.reader import BagError, BagMessage, BagReader, Warn
from i2c_ros.planner.goal_messages import goal_from_joints, goal_from_pose
from i2c_ros.planner.goals import Goal, GoalError
from i2c_ros.tasks import Task
from i2c_ros.wire import names
from i2c_ros.wire.decode import (
    MessageError,
    command_from_msg,
    covariance_from_msg,
    stamp_to_ns,
    state_from_msg,
)

_NS = 1_000_000_000
_READ_ERRORS = (BagError, ValueError, TypeError, AttributeError, IndexError)


def recorded_efforts(msg: Any) -> np.ndarray | None:
    """A command's efforts as recorded, in message order, any format; ``None`` if unreadable."""
    try:
        if hasattr(msg, 'points'):
            values = msg.points[0].effort if msg.points else []
        else:
            values = msg.data if hasattr(msg, 'data') else msg.effort
        return np.asarray(values, dtype=float).reshape(-1)
    except (AttributeError, TypeError, ValueError, IndexError):
        return None


class BagPass:
    """Dispatch each message of a bag to the tracks (module docstring).

    ``task_name`` (with ``task_args``) forces the task and ``dt`` its step
    (:class:`~.run_task.RunTask`); ``warn`` takes each warning as it comes. :attr:`topics`
    (always there) counts every topic and gives the log-time origin.
    """

    def __init__(self, tracks: Iterable[Track], warn: Warn | None = None,
                 task_name: str | None = None, task_args: str = '',
                 dt: float | None = None) -> None:
        self.warnings: list[str] = []
        self._echo = warn or (lambda _text: None)
        self.run = RunTask(self.warn, task_name, task_args, dt)
        self.topics = TopicTrack()
        self.tracks: list[Track] = [self.topics, *tracks]
        self.metadata: dict[str, dict[str, str]] = {}
        self._roles: dict[str, str] = {}
        self._bad: dict[str, int] = {}
        self._handlers: dict[str, Callable[[BagMessage], None]] = {
            names.STATE_TOPIC: self._on_state, names.COMMAND_TOPIC: self._on_command,
            names.COVARIANCE_TOPIC: self._on_covariance, names.PLAN_TOPIC: self._on_plan,
            names.DIAGNOSTICS_TOPIC.lstrip('/'): self._on_diagnostics,
            names.POLICY_TOPIC: self._on_policy, names.APPLIED_INPUT_TOPIC: self._on_applied,
            names.GOAL_POSE_TOPIC: partial(self._on_goal, goal_from_pose),
            names.GOAL_JOINTS_TOPIC: partial(self._on_goal, goal_from_joints)}

    @property
    def task(self) -> Task | None:
        """The run's task (``None`` while unknown)."""
        return self.run.task

    def warn(self, text: str) -> None:
        """Keep a warning (:attr:`warnings`) and pass it on."""
        self.warnings.append(text)
        self._echo(text)

    def set_metadata(self, metadata: Metadata) -> None:
        """Take the bag's metadata records (before the messages, and again after them)."""
        self.metadata = {k: dict(v) for k, v in metadata.items()}
        recorded = simulator_parameters(metadata).get(names.TOPIC_NAMES)
        if isinstance(recorded, dict):
            self._roles = {str(v).lstrip('/'): str(k) for k, v in recorded.items()}
        self.run.use_metadata(metadata)

    def add(self, m: BagMessage) -> None:
        """Take one message (call in log-time order)."""
        role = self._roles.get(m.key, m.key)
        for track in self.tracks:
            track.on_message(m, role)
        handler = self._handlers.get(role)
        if handler is None:
            return
        try:
            handler(m)
        except _READ_ERRORS as err:
            n = self._bad.get(m.topic, 0) + 1
            self._bad[m.topic] = n
            if n <= 3:
                self.warn(f'skipping a bad message on {m.topic}: {err}')

    def read(self, reader: BagReader, path: str | os.PathLike[str]) -> None:
        """Read every message of the open bag ``reader`` (of ``path``) once.

        The metadata records first, the messages next, then the records written at the end
        of the file (a summary); a bag without messages gets a reader warning.
        """
        self.set_metadata(reader.read_metadata())
        for message in reader.messages():
            self.add(message)
        self.set_metadata({**self.metadata, **reader.metadata})
        if reader.message_count == 0:
            text = f'{path}: the bag holds no messages'
            reader.warnings.append(text)
            if reader.on_warning is not None:
                reader.on_warning(text)

    def finish(self) -> None:
        """Warn with the count of every topic that had more bad messages than were shown."""
        for topic, n in self._bad.items():
            if n > 3:
                self.warn(f'skipped {n} bad messages on {topic} in all')

    def t(self, log_ns: int) -> float:
        """Log time in seconds since the bag's first message."""
        return (log_ns - (self.topics.first_ns or log_ns)) / 1e9

    def _on_state(self, m: BagMessage) -> None:
        msg = m.message
        task = self.run.by_joints(msg.name, actuated=False)
        if task is None:
            return
        x = state_from_msg(task, msg)
        stamp = stamp_to_ns(msg.header.stamp)
        t_plant, period = self.run.plant_time(task, stamp)
        s = State(m.log_time, self.t(m.log_time), stamp, x, task, t_plant, period)
        for track in self.tracks:
            track.on_state(s)

    def _on_command(self, m: BagMessage) -> None:
        """A command in any format: ``JointState``, ``Float64MultiArray``, trajectory.

        An array carries no names nor stamp: it needs the bag's recorded task and gives no
        latency.
        """
        msg = m.message
        joints = getattr(msg, 'name', None) or getattr(msg, 'joint_names', None)
        task = self.run.by_joints(joints, actuated=True) if joints else self.run.task
        if task is None:
            return
        try:
            u = command_from_msg(task, msg)
        except MessageError:
            self._reject(m, msg, task)
            raise
        c = Command(m.log_time, self.t(m.log_time), _command_stamp(msg), u, task)
        for track in self.tracks:
            track.on_command(c)

    def _reject(self, m: BagMessage, msg: Any, task: Task) -> None:
        """Hand a command that failed its checks to the tracks, if its efforts can be read."""
        efforts = recorded_efforts(msg)
        try:
            stamp = _command_stamp(msg)
        except _READ_ERRORS:
            return
        if efforts is not None:
            rejected = Command(m.log_time, self.t(m.log_time), stamp, efforts, task)
            for track in self.tracks:
                track.on_rejected_command(rejected)

    def _on_covariance(self, m: BagMessage) -> None:
        msg = m.message
        if len(msg.layout.dim) >= 2:
            cov = covariance_from_msg(msg)
        else:
            n = int(round(math.sqrt(len(msg.data))))
            if n * n != len(msg.data) or n == 0:
                raise ValueError(f'covariance of {len(msg.data)} values without a layout')
            cov = np.asarray(msg.data, dtype=float).reshape(n, n)
        for track in self.tracks:
            track.on_covariance(self.t(m.log_time), cov)

    def _on_plan(self, m: BagMessage) -> None:
        p = Plan(m, self.t(m.log_time), self.run.task)
        for track in self.tracks:
            track.on_plan(p)

    def _on_diagnostics(self, m: BagMessage) -> None:
        statuses = []
        planner_task = None
        for status in m.message.status:
            level = status.level
            level = level[0] if isinstance(level, (bytes, bytearray)) else int(level)
            s = Status(m.log_time * 1e-9, str(status.name), level,
                       {str(kv.key): str(kv.value) for kv in status.values})
            statuses.append(s)
            if is_planner_status(s.name) and s.values.get(names.TASK):
                planner_task = s.values[names.TASK]
        t = self.t(m.log_time)
        for track in self.tracks:
            track.on_statuses(t, statuses)
        self.run.by_planner(planner_task)

    def _on_policy(self, m: BagMessage) -> None:
        data = m.message.data
        if len(data) < 3:
            raise ValueError(f'policy message of {len(data)} values has no start stamp')
        start = int(data[1]) * _NS + int(data[2])
        for track in self.tracks:
            track.on_policy(m.log_time, start)

    def _on_applied(self, m: BagMessage) -> None:
        task = self.run.by_joints(m.message.name, actuated=True)
        if task is not None:
            u = command_from_msg(task, m.message)
            for track in self.tracks:
                track.on_applied(m.log_time, u)


    def _on_goal(self, read: Callable[[Any], Goal], m: BagMessage) -> None:
        """A recorded goal; one that is no goal is handed on as ``None`` (counted, not warned)."""
        try:
            goal: Goal | None = read(m.message)
        except (GoalError, TypeError, AttributeError):
            goal = None
        for track in self.tracks:
            track.on_goal(self.t(m.log_time), goal)


def _command_stamp(msg: Any) -> int:
    header = getattr(msg, 'header', None)
    return stamp_to_ns(header.stamp) if header is not None else 0


__all__ = ['BagPass', 'recorded_efforts']
