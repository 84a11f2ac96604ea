"""The goals of a run (``goal_pose``, ``goal_joints`` as the simulator recorded them), one by one.

A goal is *active* from its log time until the next goal the planner takes (or the end of
the bag). A goal the planner would refuse (:func:`~i2c_ros.planner.goals.check_goal` with
the run's task, or a message that is no goal,
:mod:`~i2c_ros.planner.goal_messages`) is counted in ``goals_refused`` and leaves the
previous goal active, as the planner does. Each state logged while a goal is active is
measured against it (:func:`~i2c_ros.planner.goals.goal_error` on the recorded state).

Per goal, in ``goals`` (a list in log-time order):

- ``kind`` (``pose`` or ``joints``), ``time_s`` (its log time, s since the bag's first
  message) and its target (``position``, ``orientation`` or ``null``, ``frame_id``; or
  ``joints``);
- ``reached``: within the tolerances (``goal_tolerance_m``, ``goal_tolerance_rad``: the
  recorded planner parameters, else :data:`TOLERANCE_M` and :data:`TOLERANCE_RAD`) from some
  state on until the goal stops being active;
- ``time_to_reach_s``: from the goal's log time to the log time of the first state of that
  final run within the tolerances (``null`` when not reached);
- ``position_error_m`` and ``orientation_error_rad``: at the last state while active
  (``null`` without one; the orientation ``null`` for a goal without one). For a joints
  goal they are its largest prismatic (m; 0 without any) and revolute (rad) joint errors,
  as :func:`~i2c_ros.planner.goals.goal_error` gives them;
- ``states``: the states measured against it.

``goal_latency_ms_p99``: the planner status's goal-to-first-replan latency, as the planner
reports it over the run (``null`` when its status carries none). Memory: a few numbers
per goal.
"""
from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from i2c_ros.analysis.recorded import Metadata, parse_float, planner_parameters
from i2c_ros.analysis.track import State, Track
from i2c_ros.planner.goals import Goal, GoalError, check_goal, goal_error, goal_reached
from i2c_ros.tasks import Task
from i2c_ros.wire import names

TOLERANCE_M = 0.005
"""Position tolerance (m) of a reached goal when the bag records no ``goal_tolerance_m``."""
TOLERANCE_RAD = 0.05
"""Angle tolerance (rad) of a reached goal when the bag records no ``goal_tolerance_rad``."""
GOAL_LATENCY_MS_P99 = names.GOAL_LATENCY_MS_P99
"""The planner status key of the goal-to-first-replan latency's p99 (ms)."""


@dataclass
class _Active:
    """A goal taken by the planner and what its states showed so far."""

    goal: Goal
    t: float
    error: tuple[float, float | None] | None = None
    within_since: float | None = None
    states: int = 0

    def add(self, t: float, error: tuple[float, float | None], tol: tuple[float, float]) -> None:
        self.error, self.states = error, self.states + 1
        if not goal_reached(error, *tol):
            self.within_since = None
        elif self.within_since is None:
            self.within_since = t

    def result(self) -> dict[str, Any]:
        goal = self.goal
        target: dict[str, Any] = {'joints': dict(goal.joints)} if goal.kind == 'joints' else {
            'position': None if goal.position is None else [float(v) for v in goal.position],
            'orientation': None if goal.orientation is None
            else [float(v) for v in goal.orientation],
            'frame_id': goal.frame_id}
        metres, radians = self.error if self.error is not None else (None, None)
        return {'kind': goal.kind, 'time_s': self.t, **target,
                'reached': self.within_since is not None,
                'time_to_reach_s': None if self.within_since is None
                else max(0.0, self.within_since - self.t),
                'position_error_m': metres, 'orientation_error_rad': radians,
                'states': self.states}


def recorded_tolerances(metadata: Metadata) -> tuple[float, float]:
    """``(goal_tolerance_m, goal_tolerance_rad)`` of the recorded planner parameters."""
    recorded = planner_parameters(metadata)
    metres = parse_float(recorded.get('goal_tolerance_m'))
    radians = parse_float(recorded.get('goal_tolerance_rad'))
    return (TOLERANCE_M if metres is None else metres,
            TOLERANCE_RAD if radians is None else radians)


class GoalTrack(Track):
    """Each goal of the run and how the states met it (module docstring).

    ``tolerances()`` gives ``(m, rad)`` when the first state of a goal is measured (the
    analysis reads them from the bag's metadata, :func:`recorded_tolerances`).
    """

    def __init__(self, tolerances: Callable[[], tuple[float, float]] | None = None) -> None:
        self._tolerances = tolerances or (lambda: (TOLERANCE_M, TOLERANCE_RAD))
        self._tol: tuple[float, float] | None = None
        self._pending: list[tuple[float, Goal]] = []
        self._done: list[_Active] = []
        self._active: _Active | None = None
        self._task: Task | None = None
        self.refused = 0

    def on_goal(self, t: float, goal: Goal | None) -> None:
        """A goal logged ``t`` s into the bag; ``None``: a message that is no goal."""
        if goal is None:
            self.refused += 1
        else:
            self._pending.append((t, goal))

    def _take_pending(self, task: Task) -> None:
        """The goals logged since the last state: each taken or refused, as the planner would."""
        for t, goal in self._pending:
            try:
                check_goal(task, goal)
            except GoalError:
                self.refused += 1
                continue
            if self._active is not None:
                self._done.append(self._active)
            self._active = _Active(goal, t)
        self._pending.clear()

    def on_state(self, s: State) -> None:
        """Take the goals logged before this state, then measure it against the active one."""
        self._task = s.task
        self._take_pending(s.task)
        if self._active is None:
            return
        if self._tol is None:
            self._tol = self._tolerances()
        try:
            error = goal_error(s.task, self._active.goal, s.x)
        except GoalError:
            return  # a state that is not finite: it measures nothing
        self._active.add(s.t, error, self._tol)

    def summary(self, planner_status: Mapping[str, str] | None = None) -> dict[str, Any]:
        """The summary's goal keys (module docstring).

        Goals logged after the last state are checked with that state's task (and have no
        states); before any state, nothing can check them and they are left out.
        """
        if self._task is not None:
            self._take_pending(self._task)
        goals = [*self._done, *([self._active] if self._active is not None else [])]
        tol = self._tol or self._tolerances()
        latency = parse_float((planner_status or {}).get(GOAL_LATENCY_MS_P99))
        return {'goals': [g.result() for g in goals], 'goals_refused': self.refused,
                'goal_tolerance_m': tol[0], 'goal_tolerance_rad': tol[1],
                GOAL_LATENCY_MS_P99: latency}


def _number(value: Any, text: str) -> str:
    return 'n/a' if value is None else text.format(value)


def goal_lines(summary: Mapping[str, Any]) -> list[str]:
    """The goals of a summary as text lines (``i2c-ros analyze``, ``i2c-ros demo``)."""
    goals = summary.get('goals') or []
    refused = summary.get('goals_refused') or 0
    if not goals and not refused:
        return []
    reached = sum(bool(g.get('reached')) for g in goals)
    lines = [f'goals: {len(goals)} ({reached} reached, {refused} refused; tolerances '
             f"{_number(summary.get('goal_tolerance_m'), '{:g} m')}, "
             f"{_number(summary.get('goal_tolerance_rad'), '{:g} rad')})"]
    for i, g in enumerate(goals, 1):
        how = (f"reached in {_number(g.get('time_to_reach_s'), '{:.2f} s')}"
               if g.get('reached') else 'not reached')
        angle = g.get('orientation_error_rad')
        lines.append(f"  {i}. {g.get('kind')} at {_number(g.get('time_s'), '{:.2f} s')}: "
                     f"{how}, error {_number(g.get('position_error_m'), '{:.4f} m')}"
                     + ('' if angle is None else f', {angle:.4f} rad'))
    latency = summary.get(GOAL_LATENCY_MS_P99)
    if latency is not None:
        lines.append(f'  goal to first replan p99: {latency:.1f} ms')
    return lines


__all__ = ['GOAL_LATENCY_MS_P99', 'GoalTrack', 'TOLERANCE_M', 'TOLERANCE_RAD', 'goal_lines',
           'recorded_tolerances']
