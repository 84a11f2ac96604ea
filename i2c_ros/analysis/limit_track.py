"""The joint limits of a run: recorded states past a position limit, the planned violation.

For a task with position limits (``Task.position_limits``, the URDF tasks; per joint
``(lower, upper)``, ``-inf, inf``: none) and joint-space states ``[q; q_dot]``:

- ``joint_limit_violations``: how many recorded states have a joint position strictly
  past its limit (a state counts once however many joints are past;
  :func:`i2c_ros.tasks.outcome.joint_limit_violations`);
- ``joint_limit_violations_by_joint``: per joint name, the states with that joint past
  its limit (only the joints with any);
- ``planned_violation_max``: the largest planned probability of violating a joint's
  position or velocity limit that the planner's statuses report
  (:data:`~i2c_ros.wire.names.PLANNED_VIOLATION_MAX`, the newest plan's at each status),
  the largest over the recorded statuses: a sample of the replans, since the status goes
  out about once a second; ``null`` when no status carries it.

All three are ``null`` for a task without position limits (or without a known task).
Memory: a count per joint.
"""
from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from i2c_ros.analysis.recorded import parse_float
from i2c_ros.analysis.track import State, Status, Track, is_planner_status
from i2c_ros.tasks import Task, outcome
from i2c_ros.wire import names

JOINT_LIMIT_VIOLATIONS = 'joint_limit_violations'
"""The summary key of the count of recorded states past a position limit."""
JOINT_LIMIT_VIOLATIONS_BY_JOINT = 'joint_limit_violations_by_joint'
"""The summary key of the per-joint counts."""
PLANNED_VIOLATION_MAX = names.PLANNED_VIOLATION_MAX
"""The summary key (and planner status key) of the planned violation probability."""


def has_position_limits(task: Task | None) -> bool:
    """Whether ``task`` has a position limit pair for each joint of joint-space states."""
    return task is not None and bool(task.position_limits) \
        and task.nx == 2 * len(task.position_limits)


class LimitTrack(Track):
    """Recorded states past a position limit and the planned violation (module docstring)."""

    def __init__(self) -> None:
        self._limits: tuple[Task, np.ndarray, np.ndarray] | None = None
        self._states = 0
        self._by_joint: np.ndarray | None = None
        self._planned: float | None = None

    def _bounds(self, task: Task) -> tuple[np.ndarray, np.ndarray]:
        """``(lower, upper)`` of ``task``, made once per task."""
        if self._limits is None or self._limits[0] is not task:
            lower, upper = np.array(task.position_limits, dtype=float).T
            self._limits = (task, lower, upper)
        return self._limits[1], self._limits[2]

    def on_state(self, s: State) -> None:
        """Count the state if a joint position is past its limit."""
        if not has_position_limits(s.task):
            return
        lower, upper = self._bounds(s.task)
        q = np.asarray(s.x, dtype=float)[None, :lower.size]
        if self._by_joint is None or self._by_joint.size != lower.size:
            self._by_joint = np.zeros(lower.size, dtype=int)
        if outcome.joint_limit_violations(q, lower, upper):
            self._states += 1
            self._by_joint += (q[0] < lower) | (q[0] > upper)

    def on_statuses(self, t: float, statuses: Sequence[Status]) -> None:
        """Keep the largest ``planned_violation_max`` of the planner's statuses."""
        for status in statuses:
            if is_planner_status(status.name):
                value = parse_float(status.values.get(PLANNED_VIOLATION_MAX))
                if value is not None and (self._planned is None or value > self._planned):
                    self._planned = value

    def summary(self, task: Task | None) -> dict[str, Any]:
        """The summary's joint-limit keys for the run's ``task`` (module docstring)."""
        if task is None or not has_position_limits(task):
            return {JOINT_LIMIT_VIOLATIONS: None, JOINT_LIMIT_VIOLATIONS_BY_JOINT: None,
                    PLANNED_VIOLATION_MAX: None}
        counts = self._by_joint if self._by_joint is not None else ()
        return {JOINT_LIMIT_VIOLATIONS: self._states,
                JOINT_LIMIT_VIOLATIONS_BY_JOINT: {
                    name: int(n) for name, n in zip(task.joint_names, counts) if n},
                PLANNED_VIOLATION_MAX: self._planned}


def limit_lines(summary: dict[str, Any]) -> list[str]:
    """The joint-limit figures as text lines (``i2c-ros analyze``); none without limits."""
    count = summary.get(JOINT_LIMIT_VIOLATIONS)
    if count is None:
        return []
    joints = summary.get(JOINT_LIMIT_VIOLATIONS_BY_JOINT) or {}
    where = f" ({', '.join(f'{j} {n}' for j, n in joints.items())})" if joints else ''
    planned = summary.get(PLANNED_VIOLATION_MAX)
    shown = 'n/a' if planned is None else f'{planned:.3g}'
    return [f'joint limits: {count} states past a position limit{where}; planned violation '
            f'max {shown}']


__all__ = ['JOINT_LIMIT_VIOLATIONS', 'JOINT_LIMIT_VIOLATIONS_BY_JOINT', 'LimitTrack',
           'PLANNED_VIOLATION_MAX', 'has_position_limits', 'limit_lines']
