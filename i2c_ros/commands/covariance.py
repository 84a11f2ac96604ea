"""``i2c-ros covariance``: covariance control on the linear system or the pendulum.

Method sections 6 and 7, evaluated in closed loop (:mod:`i2c_ros.evaluation.covariance`).
"""
from __future__ import annotations

import argparse
import json

import numpy as np

from i2c_ros.commands import CommandError

HELP = ('covariance control (linear: exact; pendulum: annealed) and the closed-loop KL to '
        'the target per iteration')


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``covariance``."""
    parser.add_argument('--task', default='linear',
                        help='linear (exact, the default) or pendulum (annealed)')
    parser.add_argument('--iterations', type=int, default=None,
                        help='covariance-control iterations (default: 30 linear, 300 '
                        'pendulum after a 200-iteration swing-up)')
    parser.add_argument('--schedule', default=None,
                        help="terminal temperature: 'exact' (beta = 0, the linear "
                        "default) or 'anneal' (beta = 1/iteration, the pendulum default)")
    parser.add_argument('--alpha', type=float, default=None,
                        help='fixed alpha of the linear system (default 1e-3)')
    parser.add_argument('--seed', type=int, default=0, help='Monte Carlo / rollout seed')
    parser.add_argument('--plot', default=None, metavar='PATH',
                        help='write the figure (plan, rollouts, start/target, KL) as PNG')
    parser.add_argument('--json', action='store_true',
                        help='print {kl, terminal_mean, terminal_cov, iterations, '
                        'kl_history}')


def run(args: argparse.Namespace) -> int:
    """Run, evaluate, print a summary (or JSON), optionally plot."""
    from i2c_ros.evaluation import covariance
    from i2c_ros.solver.constants import SCHEDULES

    if args.task not in covariance.TASKS:
        raise CommandError(f"unknown task {args.task!r}; choose from "
                           f"{', '.join(covariance.TASKS)}")
    schedule = covariance.SCHEDULE[args.task] if args.schedule is None else args.schedule
    if schedule not in SCHEDULES:
        raise CommandError(f"unknown schedule {schedule!r}; choose from "
                           f"{', '.join(SCHEDULES)}")
    if args.iterations is not None and args.iterations < 1:
        raise CommandError('--iterations must be >= 1')
    options: dict[str, object] = {'schedule': schedule, 'seed': args.seed}
    if args.alpha is not None:
        if args.task != 'linear':
            raise CommandError('--alpha applies to the linear task only (the pendulum '
                               'variant fixes alpha = 1/300)')
        if not args.alpha > 0.0:
            raise CommandError('--alpha must be positive')
        options['alpha'] = args.alpha
    result = covariance.run(args.task, args.iterations, **options)
    if args.plot:
        covariance.plot(result, args.plot)
    if args.json:
        print(json.dumps(result.summary()))
        return 0
    t = result.target
    print(f'covariance control on {result.task.name}: {result.iterations} iterations '
          f'({result.info.get("schedule")}), {result.seconds:.1f} s')
    print(f'  target mean {np.round(t.mean, 4).tolist()}, cov diag '
          f'{np.round(np.diag(t.cov), 5).tolist()}')
    print(f'  closed loop ({result.method}): mean {np.round(result.terminal_mean, 4).tolist()}'
          f', cov {np.round(result.terminal_cov, 5).tolist()}')
    marks = [i for i in (1, 5, 10, 15, 30, 100, 300) if i <= result.iterations]
    print('  KL per iteration: ' + ', '.join(
        f'{i}: {result.kl_history[i - 1]:.2e}' for i in marks) + f'; final {result.kl:.2e}')
    if args.plot:
        print(f'  wrote {args.plot}')
    return 0
