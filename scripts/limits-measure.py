"""One input-bounds rule on one task: bound ratios, p90 and mean cost over seeds, speed.

    python scripts/limits-measure.py TASK INFERENCE ITERATIONS RULE [NUV_WEIGHT] [--peer] [--jl-off]

``RULE`` is an ``input_bounds`` choice (``none``: the task's default); ``--peer`` adds the
project's iLQR with ``limits='box'`` and ``'clamp'``; ``--jl-off`` builds the task with
``joint_limits: false``; ``SMOOTH_MARGIN`` in the environment sets ``smooth_margin``. The
solve is i2c in expert mode with the default schedule; the figures are the largest
posterior input mean over the bound (``max_ratio_posterior_mean``, per input), the
noiseless cost of the policy, the p90 and mean cost of 100 rollouts per seed 0..9
(medians over seeds), the iterations until the expected cost changes by less than 1e-4
(relative) and ms per iteration. One JSON line on stdout (docs/results/limits.md).
"""
import json
import os
import sys
import time

import numpy as np

from i2c_ros import tasks
from i2c_ros.baselines import ilqr
from i2c_ros.evaluation.rollouts import rollout
from i2c_ros.numerics import jit
from i2c_ros.solver.i2c import I2C

jit.setup()

JL_OFF = '--jl-off' in sys.argv
SEEDS = 10
ROLLOUTS = 100


def ratio(task: tasks.Task, u: np.ndarray) -> np.ndarray:
    """Per input, the largest ``u / u_max`` (``u / u_min`` for negative values)."""
    hi = np.where(u > 0, u / task.u_max, u / task.u_min)
    return np.max(hi, axis=tuple(range(u.ndim - 1)))


def converged_at(costs: np.ndarray, tol: float = 1e-4) -> int:
    """The first iteration after which the expected cost changes by less than ``tol``."""
    c = np.asarray(costs)
    for i in range(1, len(c)):
        if np.all(np.abs(np.diff(c[i - 1:])) <= tol * np.abs(c[i:])):
            return i
    return len(c)


def timed(solve: object) -> tuple[object, float]:
    """``(result, seconds)`` of a call."""
    start = time.perf_counter()
    result = solve()  # type: ignore[operator]
    return result, time.perf_counter() - start


def costs(task: tasks.Task, policy: object) -> tuple[float, float, float, list[float]]:
    """Noiseless cost, median p90 and median mean over the seeds, and each seed's p90."""
    quiet = np.zeros((task.nx, task.nx))
    noiseless = float(rollout(task, policy, n=1, seed=0, process_noise=quiet).costs[0])
    p90, mean = [], []
    for seed in range(SEEDS):
        c = rollout(task, policy, n=ROLLOUTS, seed=seed).costs
        p90.append(float(np.percentile(c, 90)))
        mean.append(float(c.mean()))
    return noiseless, float(np.median(p90)), float(np.median(mean)), p90


def run(name: str, inference: str, iters: int, bounds: str | None, peer: bool = False,
        weight: float | None = None) -> dict[str, object]:
    """The figures of the module docstring."""
    task = tasks.make(name, {'joint_limits': False} if JL_OFF else {})
    kw: dict[str, object] = {} if bounds is None else {'input_bounds': bounds}
    if weight:
        kw['nuv_weight'] = weight
    if os.environ.get('SMOOTH_MARGIN'):
        kw['smooth_margin'] = float(os.environ['SMOOTH_MARGIN'])
    solver = I2C(task, inference=inference, mode='expert', **kw)
    solver.solve(iterations=2)  # compile
    sol, seconds = timed(lambda: solver.solve(iterations=iters))
    policy = sol.policy
    noiseless, p90, mean, p90s = costs(task, policy)
    out: dict[str, object] = {
        'task': name, 'bounds': bounds or 'default', 'inference': inference,
        'iterations': iters, 'nuv_weight': weight,
        'max_ratio_posterior_mean': ratio(task, sol.input_mean).round(6).tolist(),
        'max_ratio_policy_mu': ratio(task, policy.mu).round(6).tolist(),
        'noiseless': noiseless, 'p90_median_over_seeds': p90, 'p90_max': max(p90s),
        'mean_median_over_seeds': mean, 'p90s': p90s,
        'iters_to_1e-4': converged_at(sol.expected_cost_history),
        'ms_per_iter': 1e3 * seconds / iters}
    if peer:
        for limits in ('box', 'clamp'):
            r, seconds = timed(lambda limits=limits: ilqr(task, limits=limits))
            noiseless, p90, mean, p90s = costs(task, r.policy)
            out['ilqr_' + limits] = {
                'noiseless': noiseless, 'p90_median_over_seeds': p90, 'mean_median': mean,
                'p90s': p90s, 'iterations': r.iterations, 'converged': r.converged,
                'ms_per_iter': 1e3 * seconds / r.iterations,
                'max_ratio_us': ratio(task, r.us).round(6).tolist()}
    return out


if __name__ == '__main__':
    args = [a for a in sys.argv[1:] if not a.startswith('--')]
    rule = None if args[3] == 'none' else args[3]
    nuv = float(args[4]) if len(args) > 4 else None
    print(json.dumps(run(args[0], args[1], int(args[2]), rule, peer='--peer' in sys.argv,
                         weight=nuv)))
