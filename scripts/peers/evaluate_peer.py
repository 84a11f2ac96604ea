"""Score a peer's plan with the project's own rollouts, beside i2c's and the project's iLQR.

Run with the package's environment on the JSON of scripts/peers/crocoddyl_ur5.py::

    PYTHONPATH=. .venv/bin/python scripts/peers/evaluate_peer.py peer.json --seeds 10

The task is rebuilt from the peer's ``task`` and ``task_args`` (the ones
scripts/peers/export_task.py exported). The peer's controller ``u = us - K (x - xs)``
(crocoddyl's sign) becomes the project's :func:`~i2c_ros.baselines.lqr.feedback_policy`
with gains ``-K``, and :func:`i2c_ros.evaluation.rollouts.rollout` scores it exactly as it
scores i2c and iLQR (method section 8): the task's process noise, inputs clipped to the
limits, ``J`` of method section 1 on the applied inputs; ``rollouts`` per seed for seeds
``0 .. seeds-1``, rollout ``i`` of a seed with the same noise draws for every policy.
i2c (cubature, expert mode, ``--iterations`` EM iterations) and iLQR (box-DDP) are planned
here as :func:`i2c_ros.evaluation.peer.plans` plans them (``--peer-only``: neither).

Per policy: the noiseless closed-loop ``J``, per seed the p90 and the mean of ``J``, their
minimum / median / maximum over the seeds, the largest ``|u| / u_max`` of the plan per joint
and ms per iteration; for the peer also its own cost and ``J`` of its plan as it stands
(``xs``, ``us``: equal to its cost when the two costs agree).
"""
from __future__ import annotations

import argparse
import json
import sys
from typing import Any

import numpy as np

from i2c_ros import tasks
from i2c_ros.baselines.lqr import feedback_policy
from i2c_ros.evaluation.rollouts import rollout
from i2c_ros.solver.policy import Policy
from i2c_ros.tasks.task import Task


def peer_policy(task: Task, peer: dict[str, Any]) -> Policy:
    """The peer's ``u = us - K (x - xs)`` as the project's policy ``u = us + (-K)(x - xs)``."""
    xs, us, K = (np.asarray(peer[k], dtype=float) for k in ('xs', 'us', 'K'))
    if us.shape != (task.horizon, task.nu) or K.shape != (task.horizon, task.nu, task.nx):
        raise ValueError(f'the peer plan has us {us.shape}, K {K.shape}; the task needs '
                         f'({task.horizon}, {task.nu}) and ({task.horizon}, {task.nu}, '
                         f'{task.nx})')
    return feedback_policy(task, xs, us, -K)


def scores(task: Task, policy: Policy, seeds: int, rollouts: int) -> dict[str, Any]:
    """Noiseless ``J`` and, per seed, p90 and mean of ``J`` over ``rollouts`` rollouts."""
    quiet = np.zeros((task.nx, task.nx))
    noiseless = float(rollout(task, policy, n=1, process_noise=quiet).costs[0])
    rows = []
    for seed in range(seeds):
        costs = rollout(task, policy, n=rollouts, seed=seed).costs
        rows.append({'seed': seed, 'p90': float(np.percentile(costs, 90)),
                     'mean': float(np.mean(costs)), 'costs': costs})
    p90 = np.array([row['p90'] for row in rows])
    return {'noiseless_cost': noiseless,
            'p90': {'min': float(p90.min()), 'median': float(np.median(p90)),
                    'max': float(p90.max())},
            'mean': float(np.mean([row['mean'] for row in rows])), 'seeds': rows}


def input_ratio(task: Task, us: np.ndarray) -> list[float]:
    """``max_t |u_t| / u_max`` per input."""
    return [float(v) for v in (np.abs(us) / task.u_max).max(axis=0)]


def project_plans(task: Task, iterations: int, save_ilqr: str = ''
                  ) -> dict[str, tuple[Policy, dict[str, Any]]]:
    """i2c's and iLQR's policies with their solve figures (as the peer comparison plans).

    One i2c iteration runs first, so that i2c's time is the solve's, not the compilation's.
    ``save_ilqr``: a file for iLQR's plan (``xs``, ``us``; crocoddyl_ur5.py ``--init``).
    """
    from i2c_ros.evaluation.peer import plans
    from i2c_ros.solver.i2c import I2C

    I2C(task, inference='cubature', mode='expert').solve(iterations=1)
    (sol, i2c_seconds), (ilqr, ilqr_seconds) = plans(task, iterations)
    if save_ilqr:
        with open(save_ilqr, 'w', encoding='utf-8') as f:
            json.dump({'xs': ilqr.xs.tolist(), 'us': ilqr.us.tolist(), 'cost': ilqr.cost}, f)
    return {
        'i2c': (sol.policy, {'iterations': iterations, 'seconds': i2c_seconds,
                             'ms_per_iter': 1e3 * i2c_seconds / iterations,
                             'max_u_over_u_max': input_ratio(task, sol.policy.mu)}),
        'ilqr': (ilqr.policy, {'iterations': ilqr.iterations, 'converged': ilqr.converged,
                               'cost': float(ilqr.cost), 'seconds': ilqr_seconds,
                               'ms_per_iter': 1e3 * ilqr_seconds / max(ilqr.iterations, 1),
                               'max_u_over_u_max': input_ratio(task, ilqr.us)})}


def paired(results: dict[str, dict[str, Any]], name: str) -> dict[str, Any]:
    """Per seed the p90 gap of the peer to ``name`` (percent) and the peer's paired wins."""
    peer, other = results['crocoddyl']['seeds'], results[name]['seeds']
    gaps = [100.0 * (a['p90'] / b['p90'] - 1.0) for a, b in zip(peer, other)]
    wins = [float(np.mean(a['costs'] < b['costs'])) for a, b in zip(peer, other)]
    return {'p90_gap_percent': {'min': min(gaps), 'median': float(np.median(gaps)),
                                'max': max(gaps)},
            'seeds_peer_p90_lower': int(sum(g < 0.0 for g in gaps)),
            'paired_peer_lower': float(np.mean(wins))}


def evaluate(peer: dict[str, Any], seeds: int, rollouts: int, iterations: int | None,
             save_ilqr: str = '') -> dict[str, Any]:
    """The JSON of the module docstring."""
    task = tasks.make(peer['task'], peer['task_args'])
    xs, us = np.asarray(peer['xs'], dtype=float), np.asarray(peer['us'], dtype=float)
    policies = {'crocoddyl': (peer_policy(task, peer), {
        'cost': peer['cost'], 'plan_cost': float(task.cost(xs, us)),
        'iterations': peer['iterations'], 'converged': peer['converged'],
        'ms_per_iter': peer['ms_per_iter'], 'max_u_over_u_max': input_ratio(task, us),
        'max_speed': peer['max_speed'], 'steps_above_v_max': peer['steps_above_v_max']})}
    if iterations:
        policies.update(project_plans(task, iterations, save_ilqr))
    results = {name: {**figures, **scores(task, policy, seeds, rollouts)}
               for name, (policy, figures) in policies.items()}
    out: dict[str, Any] = {'task': task.name, 'task_args': peer['task_args'], 'seeds': seeds,
                           'rollouts': rollouts,
                           'process_noise': float(task.process_noise[0, 0]), **results}
    for name in results:
        if name != 'crocoddyl':
            out[f'crocoddyl_vs_{name}'] = paired(results, name)
    for result in results.values():
        for row in result['seeds']:
            del row['costs']
    return out


def main(argv: list[str]) -> int:
    """``evaluate_peer.py PEER_JSON [--seeds N] [--rollouts N] [--iterations N] [...]``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('peer_json')
    parser.add_argument('--seeds', type=int, default=10)
    parser.add_argument('--rollouts', type=int, default=100)
    parser.add_argument('--iterations', type=int, default=100,
                        help="i2c's EM iterations (cubature, expert mode)")
    parser.add_argument('--peer-only', action='store_true',
                        help='score the peer alone (no i2c or iLQR plan)')
    parser.add_argument('--save-ilqr', default='',
                        help="write iLQR's plan (xs, us) here, for crocoddyl_ur5.py --init")
    args = parser.parse_args(argv)
    with open(args.peer_json, encoding='utf-8') as f:
        peer = json.load(f)
    iterations = None if args.peer_only else args.iterations
    print(json.dumps(evaluate(peer, args.seeds, args.rollouts, iterations, args.save_ilqr),
                     indent=1))
    return 0


if __name__ == '__main__':
    from i2c_ros.numerics import jit

    jit.setup()
    sys.exit(main(sys.argv[1:]))
