"""How much a protocol figure depends on the random draw of the initial input prior.

The tasks draw the mean of the initial input prior at random (method section 7:
``mu_u ~ 1e-2 randn`` for the pendulum, ``1e-3 randn`` for the cartpole); the ``seed``
of the task factories selects the draw. EM from different draws ends in different
nearby local optima, so one draw's rollout percentiles (method section 8) carry an
initialisation spread on top of the rollout noise. :func:`solve_draws` re-runs the same
protocol (same solver options, iterations, rollouts and rollout seed) for prior seeds
``0..N-1`` and :func:`spread` summarises the percentiles over the draws.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from i2c_ros import tasks
from i2c_ros.evaluation.rollouts import rollout
from i2c_ros.solver.i2c import I2C

PERCENTILES = (10, 50, 90)


@dataclass(frozen=True)
class Draw:
    """The protocol's outcome for one input-prior draw."""

    prior_seed: int
    percentiles: tuple[float, float, float]  # rollout cost p10, p50, p90
    final_cos_theta: float                   # cos(theta_H) of the posterior mean


def solve_draws(task: str, prior_seeds: Sequence[int], iterations: int,
                solver_options: dict, rollouts: int = 100, rollout_seed: int = 0,
                expert_execution: bool = False, task_options: dict | None = None
                ) -> list[Draw]:
    """Optimise ``task`` from each prior draw and evaluate it on the same rollouts.

    ``task_options`` go to the task factory (e.g. a shorter ``horizon``).
    """
    draws = []
    for seed in prior_seeds:
        problem = tasks.make(task, seed=int(seed), **(task_options or {}))
        solver = I2C(problem, **solver_options)
        sol = solver.solve(iterations=iterations)
        policy = sol.policy.gated(expert_execution, solver.options.gate_probability)
        rolls = rollout(problem, policy, n=rollouts, seed=rollout_seed)
        p10, p50, p90 = rolls.percentiles(*PERCENTILES)
        cos = float(np.cos(sol.state_mean[-1, problem.upright_index]))
        draws.append(Draw(int(seed), (p10, p50, p90), cos))
    return draws


def spread(draws: Sequence[Draw]) -> dict[str, list[float]]:
    """Median, minimum and maximum over the draws of each percentile (p10, p50, p90)."""
    if not draws:
        raise ValueError('no draws to summarise')
    table = np.array([d.percentiles for d in draws])
    return {'median': np.median(table, axis=0).tolist(), 'min': table.min(axis=0).tolist(),
            'max': table.max(axis=0).tolist()}
