"""``i2c-ros solve``: optimise a built-in task and evaluate it on the protocol of section 8."""
from __future__ import annotations

import argparse
import json

import numpy as np

from i2c_ros.evaluation import prior_draws
from i2c_ros.evaluation.rollouts import rollout
from i2c_ros.inference.rules import RULES
from i2c_ros.solver.constants import GATES, MODES

HELP = 'optimise a swing-up with i2c and evaluate 100 rollouts on the stochastic plant'
DEFAULT_ITERATIONS = {'pendulum': 200, 'cartpole': 100}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``solve``."""
    parser.add_argument('--task', choices=sorted(DEFAULT_ITERATIONS), default='pendulum')
    parser.add_argument('--iterations', type=int, default=None,
                        help='EM iterations (default: 200 pendulum, 100 cartpole)')
    parser.add_argument('--inference', choices=sorted(RULES), default='cubature')
    parser.add_argument('--mode', choices=sorted(MODES), default='expert')
    parser.add_argument('--gate', choices=sorted(GATES), default='soft',
                        help='expert weight during optimisation (method section 2)')
    ce = parser.add_mutually_exclusive_group()
    ce.add_argument('--ce', dest='ce', action='store_true', default=True,
                    help='certainty equivalent: plan without process noise (default)')
    ce.add_argument('--stochastic', dest='ce', action='store_false',
                    help='S setting: plan with the plant process noise')
    parser.add_argument('--alpha', type=float, default=None,
                        help="initial alpha (default: the task's, method section 7)")
    parser.add_argument('--alpha-damping', type=float, default=0.95, metavar='C',
                        help='M-step damping c in [0, 1] (method section 5; default 0.95)')
    parser.add_argument('--freeze-alpha', action='store_true', help='keep alpha fixed')
    parser.add_argument('--execute', choices=('linear', 'expert'), default='linear',
                        help='rollout policy: time-varying linear (the reference protocol) '
                        'or the expert controller')
    parser.add_argument('--rollouts', type=int, default=100)
    parser.add_argument('--seed', type=int, default=0, help='rollout noise seed')
    parser.add_argument('--prior-seed', type=int, default=0,
                        help='draw of the random initial input prior mean (method section 7)')
    parser.add_argument('--prior-seeds', type=int, default=1, metavar='N',
                        help='also solve the prior draws 0..N-1 and report the spread of the '
                        'percentiles over them (same rollouts)')
    parser.add_argument('--unsmoothed-terminal', action='store_true',
                        help='ablation: the research code\'s smoother, which never sees the '
                        'terminal cost (method section 2, step 4)')
    parser.add_argument('--json', action='store_true', help='print one JSON object')


def run(args: argparse.Namespace) -> int:
    """Optimise, roll out, print a summary (or JSON)."""
    from i2c_ros import I2C, tasks

    iterations = DEFAULT_ITERATIONS[args.task] if args.iterations is None else args.iterations
    if iterations < 1:
        raise ValueError('--iterations must be >= 1')
    if args.rollouts < 1:
        raise ValueError('--rollouts must be >= 1')
    if args.prior_seeds < 1:
        raise ValueError('--prior-seeds must be >= 1')
    task = tasks.make(args.task, seed=args.prior_seed)
    options = dict(inference=args.inference, mode=args.mode, gate=args.gate,
                   certainty_equivalent=args.ce, smooth_terminal=not args.unsmoothed_terminal,
                   alpha=args.alpha, alpha_damping=args.alpha_damping,
                   alpha_adaptive=not args.freeze_alpha)
    solver = I2C(task, **options)
    solver.solve(iterations=1)
    sol = solver.solve(iterations=iterations)
    policy = sol.policy.gated(args.execute == 'expert', solver.p)
    rolls = rollout(task, policy, n=args.rollouts, seed=args.seed)
    noiseless = rollout(task, policy, n=1, process_noise=np.zeros((task.nx, task.nx)))
    p10, p50, p90 = rolls.percentiles(10, 50, 90)
    k = task.upright_index
    result = {
        'task': task.name, 'iterations': iterations, 'inference': args.inference,
        'mode': args.mode, 'setting': 'CE' if args.ce else 'S', 'execute': args.execute,
        'final_state': sol.state_mean[-1].tolist(),
        'final_cos_theta': float(np.cos(sol.state_mean[-1, k])),
        'noiseless_rollout_cos_theta': float(np.cos(noiseless.states[0, -1, k])),
        'expected_cost': sol.expected_cost, 'alpha': sol.alpha,
        'ms_per_iteration': sol.ms_per_iteration,
        'rollouts': args.rollouts, 'seed': args.seed, 'prior_seed': args.prior_seed,
        'smooth_terminal': solver.smooth_terminal, 'alpha0': solver.alpha0,
        'alpha_adaptive': solver.alpha_adaptive, 'alpha_damping': solver.alpha_damping,
        'rollout_cost_p10': p10, 'rollout_cost_p50': p50, 'rollout_cost_p90': p90,
        'noiseless_rollout_cost': float(noiseless.costs[0]),
        'success_rate': float(np.mean(np.cos(rolls.states[:, -1, k]) > 0.95)),
    }
    draws = []
    if args.prior_seeds > 1:
        others = [k for k in range(args.prior_seeds) if k != args.prior_seed]
        solved = {d.prior_seed: d for d in prior_draws.solve_draws(
            args.task, others, iterations, options, args.rollouts, args.seed,
            args.execute == 'expert')}
        solved[args.prior_seed] = prior_draws.Draw(args.prior_seed, (p10, p50, p90),
                                                   result['final_cos_theta'])
        draws = [solved[k] for k in range(args.prior_seeds)]
        result['prior_draws'] = [{'prior_seed': d.prior_seed, 'rollout_cost_p10_p50_p90':
                                  list(d.percentiles), 'final_cos_theta': d.final_cos_theta}
                                 for d in draws]
        result['prior_spread'] = prior_draws.spread(draws)
    if args.json:
        print(json.dumps(result))
        return 0
    print(f"i2c {args.mode} ({result['setting']}, {args.inference}) on {task.name}: "
          f"{iterations} iterations, {sol.ms_per_iteration:.2f} ms/iteration")
    print(f"  posterior x_H = {np.round(sol.state_mean[-1], 4).tolist()}  "
          f"cos(theta_H) = {result['final_cos_theta']:.4f}")
    print(f"  expected cost {sol.expected_cost:.1f}, alpha {sol.alpha:.4g}")
    print(f"  {args.rollouts} rollouts ({args.execute} policy, seed {args.seed}): cost "
          f"p10/p50/p90 = {p10 / 1e3:.2f} / {p50 / 1e3:.2f} / {p90 / 1e3:.2f} x1e3, "
          f"success {100 * result['success_rate']:.0f} %")
    if draws:
        print(f'  over the input-prior draws 0..{len(draws) - 1} (same rollouts), x1e3:')
        for d in draws:
            print(f'    prior seed {d.prior_seed}: p10/p50/p90 = '
                  + ' / '.join(f'{v / 1e3:.2f}' for v in d.percentiles))
        for key, values in result['prior_spread'].items():
            print(f'    {key:>6}: ' + ' / '.join(f'{v / 1e3:.2f}' for v in values))
    return 0
