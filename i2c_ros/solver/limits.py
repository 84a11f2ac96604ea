"""Chance-constrained joint limits: tighten by the posterior, re-solve (method sections 2, 5).

A task with ``limit_confidence`` ``p`` (:mod:`i2c_ros.tasks.robots.joint_limits`) holds
each joint limit with probability ``p`` under the planned state distribution: the limit
features' bounds move in by ``z_p sigma`` (``sigma`` the posterior marginal's standard
deviation, the largest over the horizon per joint, since the features are the same at
every step). The posterior depends on the bounds, so :func:`solve_within_limits` runs
the EM iterations, tightens from the posterior they end with, and continues warm-started
(the previous posterior as the prior, method section 5) for ``rounds`` rounds of
``refine`` iterations each; every round is one more solve of the same compiled model with
new parameters. :func:`planned_violation` is what a replan reports: per joint, the
largest planned probability of violating the URDF limit over the horizon.
"""
from __future__ import annotations

import numpy as np

from i2c_ros.solver.i2c import I2C
from i2c_ros.solver.solution import Solution
from i2c_ros.tasks.robots import joint_limits as jl

CHANCE_ROUNDS = 3
"""Tightening rounds after the first solve (the margins change by < 1 % after the third
on the UR5 reach, docs/results/limits.md)."""
REFINE_ITERATIONS = 20
"""EM iterations of each round after the first solve."""


def solve_within_limits(solver: I2C, iterations: int, rounds: int = CHANCE_ROUNDS,
                        refine: int = REFINE_ITERATIONS, **solve_args: object
                        ) -> tuple[I2C, Solution]:
    """``(solver, solution)``: ``solver``'s solve, tightened to its ``limit_confidence``.

    Without a ``limit_confidence`` (or joint limits) one plain solve. The returned solver
    is of the tightened task (its policy is the solution's); ``solve_args`` go to the
    first :meth:`I2C.solve` (``x0``, ``warm_start``, ``shift``, ``x0_cov``).
    """
    sol = solver.solve(iterations, **solve_args)  # type: ignore[arg-type]
    limits = solver.task.joint_limits
    if not isinstance(limits, jl.JointLimits) or limits.confidence is None:
        return solver, sol
    x0, x0_cov = sol.x0, sol.x0_cov
    for _ in range(int(rounds)):
        position, velocity = jl.horizon_margins(sol.state_cov, limits.confidence)
        solver = I2C(jl.tightened(solver.task, position, velocity), solver.options)
        sol = solver.solve(int(refine), x0=x0, warm_start=sol, x0_cov=x0_cov)
    return solver, sol


def planned_violation(solver: I2C, sol: Solution) -> tuple[np.ndarray, np.ndarray]:
    """Per joint, the largest planned probability of violation over the horizon.

    ``(positions (n,), velocities (n,))`` from the posterior marginals of ``sol``
    (:func:`~i2c_ros.tasks.robots.joint_limits.planned_violation`); zeros for a task
    without joint limits.
    """
    limits = solver.task.joint_limits
    if not isinstance(limits, jl.JointLimits):
        n = solver.task.nx // 2
        return np.zeros(n), np.zeros(n)
    positions, velocities = jl.planned_violation(limits, sol.state_mean, sol.state_cov)
    return positions.max(axis=0), velocities.max(axis=0)


__all__ = ['CHANCE_ROUNDS', 'REFINE_ITERATIONS', 'planned_violation', 'solve_within_limits']
