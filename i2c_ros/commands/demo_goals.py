"""``i2c-ros demo --goals FILE``: a sequence of goals sent to the planner while the loop runs.

FILE is YAML, a list of goals, each sent at ``at`` seconds after the closed loop starts::

    - {at: 0.0, position: [0.45, 0.25, 0.45]}                      # goal_pose, point only
    - {at: 3.5, position: [0.4, 0.1, 0.3], orientation: [1, 0, 0, 0], frame_id: world}
    - {at: 7.0, joints: {shoulder_pan_joint: 0.3, ...}}             # goal_joints

``position`` (three numbers, m) with optional ``orientation`` (a quaternion ``x, y, z, w``)
and ``frame_id`` (the URDF's root link, or empty) is a pose goal; ``joints`` (name ->
position) with optional ``velocities`` (name -> velocity) a joints goal. Every goal is
checked against the task before any node starts
(:func:`~i2c_ros.planner.goals.check_goal`), so a bad file, a bad goal or a goal after
the run's end is one line and exit code 2 (:class:`~i2c_ros.commands.CommandError`).

Orientation goals need the task's orientation feature (``orientation_weight`` or
``target_orientation`` in ``task_args``): when a goal has an orientation and the task
arguments set neither, the demo adds ``orientation_weight`` at
:data:`~i2c_ros.tasks.robots.urdf.ORIENTATION_PER_POSITION` times the task's position
weight (0.016 rad cost as much as 5 mm; for the UR5, 1000), for both nodes and the
analysis, says so in one line and records it (``task_args`` in the summary).
Position-only goals leave the task as it is.

The demo publishes each goal at its time (:class:`GoalSchedule`, through
:class:`i2c_ros.ros.goal_publisher.GoalPublisher`); its summary gains ``goals``: the
analysis's per-goal figures (:mod:`i2c_ros.analysis.goal_track`) with each goal's ``at_s``.
"""
from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from i2c_ros.commands import CommandError
from i2c_ros.planner.goals import Goal, GoalError, check_goal, joints_goal, pose_goal
from i2c_ros.tasks import Task, TaskError, parse_task_args

POSE_KEYS = ('at', 'position', 'orientation', 'frame_id')
JOINTS_KEYS = ('at', 'joints', 'velocities')
ORIENTATION_ARGS = ('orientation_weight', 'target_orientation')


@dataclass(frozen=True)
class TimedGoal:
    """A goal and when to send it: ``at`` seconds after the closed loop starts."""

    at: float
    goal: Goal


def _fail(path: Path, text: str) -> CommandError:
    return CommandError(f'the goals file {path}: {text}')


def _numbers(path: Path, where: str, name: str, value: object, n: int) -> list[float]:
    if not isinstance(value, (list, tuple)) or len(value) != n or \
            not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
        raise _fail(path, f'{where}: {name} must be a list of {n} numbers, got {value!r}')
    return [float(v) for v in value]


def _by_name(path: Path, where: str, name: str, value: object) -> dict[str, float]:
    if not isinstance(value, Mapping) or not value or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in value.values()):
        raise _fail(path, f'{where}: {name} must map joint names to numbers, got {value!r}')
    return {str(k): float(v) for k, v in value.items()}


def _entry(path: Path, i: int, entry: object) -> TimedGoal:
    where = f'goal {i}'
    if not isinstance(entry, Mapping):
        raise _fail(path, f'{where} must be a mapping with at and position or joints, got '
                    f'{entry!r}')
    at = entry.get('at')
    if not isinstance(at, (int, float)) or isinstance(at, bool) or not math.isfinite(at) \
            or at < 0:
        raise _fail(path, f'{where}: at must be a number of seconds >= 0, got {at!r}')
    if ('position' in entry) == ('joints' in entry):
        raise _fail(path, f'{where} must have either position or joints')
    keys = POSE_KEYS if 'position' in entry else JOINTS_KEYS
    unknown = sorted(str(k) for k in entry if k not in keys)
    if unknown:
        raise _fail(path, f"{where}: unknown keys {unknown}; a {keys[1]} goal takes "
                    f"{', '.join(keys)}")
    if 'joints' in entry:
        velocities = entry.get('velocities')
        return TimedGoal(float(at), joints_goal(
            _by_name(path, where, 'joints', entry['joints']),
            None if velocities is None else _by_name(path, where, 'velocities', velocities)))
    orientation = entry.get('orientation')
    frame = entry.get('frame_id', '')
    if not isinstance(frame, str):
        raise _fail(path, f'{where}: frame_id must be text, got {frame!r}')
    return TimedGoal(float(at), pose_goal(
        _numbers(path, where, 'position', entry['position'], 3),
        None if orientation is None else _numbers(path, where, 'orientation', orientation, 4),
        frame))


def read_goals(path: str | Path) -> list[TimedGoal]:
    """The goals of the YAML file ``path`` (module docstring), in the order of ``at``."""
    import yaml

    path = Path(path)
    try:
        doc = yaml.safe_load(path.read_text(encoding='utf-8'))
    except OSError as error:
        raise _fail(path, f'cannot be read: {error.strerror or error}') from None
    except yaml.YAMLError as error:
        first = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise _fail(path, f'is not YAML: {first}') from None
    if not isinstance(doc, list) or not doc:
        raise _fail(path, 'must be a non-empty list of goals')
    goals = [_entry(path, i, entry) for i, entry in enumerate(doc, 1)]
    return sorted(goals, key=lambda g: g.at)


def check_goals(path: str | Path, task: Task, goals: Sequence[TimedGoal],
                duration: float) -> None:
    """Every goal taken by ``task`` and sent before the run ends, else a CommandError."""
    for i, timed in enumerate(goals, 1):
        if timed.at >= duration:
            raise _fail(Path(path), f'goal {i} at {timed.at:g} s comes after the run '
                        f'(--duration {duration:g})')
        try:
            check_goal(task, timed.goal)
        except GoalError as error:
            raise _fail(Path(path), f'goal {i} (at {timed.at:g} s): {error}') from None


def orientation_args(task: Task, task_args: str, goals: Sequence[TimedGoal]
                     ) -> dict[str, Any] | None:
    """The task arguments with ``orientation_weight`` added (module docstring).

    ``None``: no change (no orientation asked, already given, or a task without cost
    weights).
    """
    if not any(g.goal.orientation is not None for g in goals):
        return None
    try:
        args = parse_task_args(task_args or None)
    except TaskError as error:
        raise CommandError(str(error)) from None
    weights = task.cost_weights
    if any(name in args for name in ORIENTATION_ARGS) or weights is None:
        return None
    from i2c_ros.tasks.robots.urdf import ORIENTATION_PER_POSITION

    return {**args, 'orientation_weight': ORIENTATION_PER_POSITION * weights.position_weight}


def args_text(args: Mapping[str, Any]) -> str:
    """Task arguments as the text the nodes take (JSON, which is YAML)."""
    try:
        return json.dumps(dict(args))
    except TypeError as error:
        raise CommandError(f'task_args cannot be passed on with the goals: {error}') from None


class GoalSchedule:
    """Send each goal once its time has come (``publish(goal)`` sends it)."""

    def __init__(self, goals: Sequence[TimedGoal], publish: Callable[[Goal], None]) -> None:
        self._goals = list(goals)
        self._publish = publish
        self.sent_at: list[float] = []
        """When each goal went out, in seconds after the start (the caller's clock)."""

    def due(self, elapsed: float) -> int:
        """Send the goals whose ``at`` is at most ``elapsed``; returns how many went out."""
        sent = 0
        while len(self.sent_at) < len(self._goals) and \
                self._goals[len(self.sent_at)].at <= elapsed:
            self._publish(self._goals[len(self.sent_at)].goal)
            self.sent_at.append(elapsed)
            sent += 1
        return sent

    @property
    def topics(self) -> set[str]:
        """The goal topics this schedule sends on."""
        from i2c_ros.wire import names

        return {names.GOAL_POSE_TOPIC if g.goal.kind == 'pose' else names.GOAL_JOINTS_TOPIC
                for g in self._goals}


def with_times(analysed: Sequence[Mapping[str, Any]], goals: Sequence[TimedGoal]
               ) -> list[dict[str, Any]]:
    """The analysis's goals with each one's ``at_s`` from the file (matched in order)."""
    out = [dict(g) for g in analysed]
    if len(out) == len(goals):
        for entry, timed in zip(out, goals, strict=True):
            entry['at_s'] = timed.at
    return out


def goals_text(goals: Sequence[Mapping[str, Any]]) -> str:
    """The demo summary's ``goals`` line: how many reached, each time and error."""
    reached = sum(bool(g.get('reached')) for g in goals)
    parts = []
    for g in goals:
        time_to = g.get('time_to_reach_s')
        error = g.get('position_error_m')
        angle = g.get('orientation_error_rad')
        parts.append(('in ' + (f'{time_to:.2f} s' if time_to is not None else 'n/a')
                      if g.get('reached') else 'not reached')
                     + (f' ({error * 1e3:.1f} mm' if error is not None else ' (n/a')
                     + (f', {angle:.3f} rad)' if angle is not None else ')'))
    return f"{reached} of {len(goals)} reached: " + '; '.join(parts)


__all__ = ['GoalSchedule', 'TimedGoal', 'args_text', 'check_goals', 'goals_text',
           'orientation_args', 'read_goals', 'with_times']
