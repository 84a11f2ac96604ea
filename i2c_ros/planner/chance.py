"""Chance-constrained joint limits in the receding horizon (method sections 2, 5).

A task with ``limit_confidence`` ``p`` holds each joint limit with probability ``p`` under
the planned state distribution: its limit features' bounds move in by ``z_p sigma``, the
posterior marginal's standard deviation ``sigma`` the largest over the horizon per joint
(:func:`~i2c_ros.tasks.robots.joint_limits.horizon_margins`). Offline,
:func:`~i2c_ros.solver.limits.solve_within_limits` iterates solve and tightening; in the
receding horizon each replan's posterior sets the margins of the next replan, so the
tightening follows the plan at no extra solve. :func:`tightened_for` gives the task with
the margins of a solution, or ``None`` when they are as they are (within
:data:`MARGIN_RTOL` and :data:`MARGIN_ATOL`), so the solver is rebuilt only when they move.
"""
from __future__ import annotations

import numpy as np

from i2c_ros.solver.solution import Solution
from i2c_ros.tasks import Task
from i2c_ros.tasks.robots import joint_limits as jl

MARGIN_RTOL = 0.1
"""Margins within this fraction of the ones applied are left as they are."""
MARGIN_ATOL = 1e-4
"""And within this (rad, rad/s, or m)."""


def tightened_for(task: Task, sol: Solution) -> Task | None:
    """``task`` with the chance margins of ``sol``'s posterior, or ``None`` (module doc)."""
    limits = task.joint_limits
    if not isinstance(limits, jl.JointLimits) or limits.confidence is None:
        return None
    position, velocity = jl.horizon_margins(sol.state_cov, limits.confidence)
    if np.allclose(position, limits.chance_position, rtol=MARGIN_RTOL, atol=MARGIN_ATOL) \
            and np.allclose(velocity, limits.chance_velocity, rtol=MARGIN_RTOL,
                            atol=MARGIN_ATOL):
        return None
    return jl.tightened(task, position, velocity)


__all__ = ['MARGIN_ATOL', 'MARGIN_RTOL', 'tightened_for']
