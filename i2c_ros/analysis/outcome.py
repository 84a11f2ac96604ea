"""Whether a recorded run reached its task's goal, as the figures of a run's summary.

The rules are :mod:`i2c_ros.tasks.outcome`; here they are applied to a run's states (times
in seconds, any origin) and named as the demo reports them: ``upright`` (swing-up tasks:
upright through the last ``UPRIGHT_HOLD_S``), and for tasks with a Cartesian target
``reached`` (within ``REACH_TOLERANCE_M`` through the last ``UPRIGHT_HOLD_S``),
``final_position_error_m`` (at the last state), ``max_position_error_last_s_m`` and
``time_to_target_s`` (from the first state; ``None`` if it never settles).
"""
from __future__ import annotations

import numpy as np

from i2c_ros.tasks import Task, outcome


def goal_figures(task: Task, t: np.ndarray, states: np.ndarray) -> dict[str, object]:
    """The goal figures of a run (module docstring); ``{}`` without states or a goal."""
    if states.size == 0:
        return {}
    out: dict[str, object] = {}
    if task.upright_index is not None:
        out['upright'] = outcome.held_to_end(t, outcome.upright_states(task, states))
    reach = outcome.reach(task, t, states)
    if reach is not None:
        out.update(reached=reach.reached, final_position_error_m=reach.final_error_m,
                   max_position_error_last_s_m=reach.max_error_last_s_m,
                   time_to_target_s=reach.time_to_target_s)
    return out


__all__ = ['goal_figures']
