"""The time to upright of a run, in plant time (:mod:`~i2c_ros.analysis.run_task`).

The rule is :func:`i2c_ros.tasks.outcome.first_held` over the upright flags of the states
(:func:`~i2c_ros.tasks.outcome.upright`): the first plant time (s since the first state)
from which the states stay upright for ``UPRIGHT_HOLD_S`` or to the end of the bag;
``None`` when they never do, or for a task without an upright coordinate.
"""
from __future__ import annotations

from typing import Any

from i2c_ros.analysis.track import State, Track
from i2c_ros.tasks import Task, outcome


class UprightTrack(Track):
    """The time to upright (module docstring)."""

    def __init__(self) -> None:
        self._held = outcome.FirstHeld()

    def on_state(self, s: State) -> None:
        """Take one state's plant time and whether it is upright."""
        if s.task.upright_index is not None:
            self._held.add(s.t_plant, outcome.upright(s.task, s.x))

    def summary(self, task: Task | None) -> dict[str, Any]:
        """``time_to_upright_s`` and whether the run's ``task`` defines upright at all."""
        return {'time_to_upright_s': self._held.time,
                'upright_defined': bool(task is not None and task.upright_index is not None)}


__all__ = ['UprightTrack']
