"""``i2c-ros solve``: optimise a task and evaluate it on the protocol of section 8.

``--task`` is a built-in name, an installed plugin's name or ``package.module:factory``
(:mod:`i2c_ros.tasks.registry`), ``--task-args`` the factory's keyword arguments as YAML
or JSON. Swing-up figures (``final_cos_theta``, ``success_rate``) are reported for tasks
that define an upright angle and left out for the others.
"""
from __future__ import annotations

import argparse
import json
import math
from collections.abc import Callable
from typing import Any

import numpy as np

from i2c_ros.commands import add_task_arguments
from i2c_ros.evaluation import prior_draws
from i2c_ros.evaluation.rollouts import rollout
from i2c_ros.solver.options import OPTIONS, Option, SolverOptions

HELP = 'optimise a task with i2c and evaluate 100 rollouts on the stochastic plant'
DEFAULT_ITERATIONS = {'pendulum': 200, 'cartpole': 100}
OTHER_ITERATIONS = 100
SOLVER_FLAGS = {'inference': '--inference', 'mode': '--mode', 'gate': '--gate',
                'certainty_equivalent': '--ce/--stochastic', 'alpha': '--alpha',
                'alpha_damping': '--alpha-damping', 'alpha_max': '--alpha-max',
                'alpha_adaptive': '--freeze-alpha', 'smooth_terminal': '--unsmoothed-terminal',
                'schedule': '--schedule', 'input_bounds': '--input-bounds',
                'nuv_weight': '--nuv-weight', 'smooth_margin': '--smooth-margin'}
"""The solver options of :mod:`i2c_ros.solver.options` that ``solve`` sets, by their flags."""


def _value(opt: Option) -> Callable[[str], object]:
    """An argparse ``type`` that parses and checks one value of ``opt``."""
    def parse(text: str) -> object:
        value = opt.kind(text)
        reason = opt.check(value)
        if reason:
            raise argparse.ArgumentTypeError(reason)
        return value

    parse.__name__ = opt.kind.__name__
    return parse


def _add(parser: argparse.ArgumentParser, name: str, **kwargs: Any) -> None:
    """A flag for option ``name``: default, choices, type and help from its :class:`Option`."""
    opt = OPTIONS[name]
    if opt.choices:
        kwargs['choices'] = opt.choices
    else:
        kwargs['type'] = _value(opt)
    parser.add_argument(SOLVER_FLAGS[name], dest=name, default=opt.default,
                        help=f'{opt.description} (default: %(default)s)', **kwargs)


def _switch(parser: argparse.ArgumentParser, name: str, help: str) -> None:
    """A flag that turns the boolean option ``name`` away from its default."""
    default = OPTIONS[name].default
    parser.add_argument(SOLVER_FLAGS[name], dest=name, default=default,
                        action='store_false' if default else 'store_true', help=help)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``solve``; the solver's come from :mod:`i2c_ros.solver.options`."""
    add_task_arguments(parser, 'pendulum', 'pendulum')
    parser.add_argument('--iterations', type=int, default=None,
                        help='EM iterations (default: 200 pendulum, 100 otherwise)')
    _add(parser, 'inference')
    _add(parser, 'mode')
    _add(parser, 'gate')
    _add(parser, 'schedule')
    ce = parser.add_mutually_exclusive_group()
    default = OPTIONS['certainty_equivalent'].default
    ce.add_argument('--ce', dest='certainty_equivalent', action='store_true', default=default,
                    help='certainty equivalent: plan without process noise'
                    + (' (default)' if default else ''))
    ce.add_argument('--stochastic', dest='certainty_equivalent', action='store_false',
                    default=default, help='S setting: plan with the plant process noise'
                    + ('' if default else ' (default)'))
    _add(parser, 'alpha')
    _add(parser, 'alpha_damping', metavar='C')
    _add(parser, 'alpha_max')
    _switch(parser, 'alpha_adaptive', 'keep alpha fixed')
    _add(parser, 'input_bounds')
    _add(parser, 'nuv_weight')
    _add(parser, 'smooth_margin')
    parser.add_argument('--execute', choices=('linear', 'expert'), default='linear',
                        help='rollout policy: time-varying linear (the reference protocol) '
                        'or the expert controller')
    parser.add_argument('--rollouts', type=int, default=100, metavar='N',
                        help='rollouts on the stochastic plant (protocol noise)')
    parser.add_argument('--seed', type=int, default=0, help='rollout noise seed')
    parser.add_argument('--prior-seed', type=int, default=0,
                        help='draw of the random initial input prior mean (method section 7)')
    parser.add_argument('--prior-seeds', type=int, default=1, metavar='N',
                        help='also solve the prior draws 0..N-1 and report the spread of the '
                        'percentiles over them (same rollouts)')
    _switch(parser, 'smooth_terminal',
            'ablation: the research code\'s smoother, which never sees the terminal cost '
            '(method section 2, step 4)')
    parser.add_argument('--json', action='store_true', help='print one JSON object')


def run(args: argparse.Namespace) -> int:
    """Optimise, roll out, print a summary (or JSON)."""
    from i2c_ros import tasks
    from i2c_ros.solver.i2c import I2C

    iterations = DEFAULT_ITERATIONS.get(args.task, OTHER_ITERATIONS) if args.iterations is None \
        else args.iterations
    if iterations < 1:
        raise ValueError('--iterations must be >= 1')
    if args.rollouts < 1:
        raise ValueError('--rollouts must be >= 1')
    if args.prior_seeds < 1:
        raise ValueError('--prior-seeds must be >= 1')
    task = tasks.make(args.task, args.task_args, optional={'seed': args.prior_seed})
    chosen = SolverOptions.from_mapping({name: getattr(args, name) for name in SOLVER_FLAGS})
    solver = I2C(task, chosen)
    solver.solve(iterations=1)
    sol = solver.solve(iterations=iterations)
    policy = sol.policy.gated(args.execute == 'expert', chosen.gate_probability)
    rolls = rollout(task, policy, n=args.rollouts, seed=args.seed)
    noiseless = rollout(task, policy, n=1, process_noise=np.zeros((task.nx, task.nx)))
    p10, p50, p90 = rolls.percentiles(10, 50, 90)
    k = task.upright_index
    result: dict[str, Any] = {
        'task': task.name, 'task_spec': args.task, 'iterations': iterations,
        'inference': args.inference,
        'mode': args.mode, 'setting': 'CE' if chosen.certainty_equivalent else 'S',
        'execute': args.execute,
        'final_state': sol.state_mean[-1].tolist(),
        'expected_cost': sol.expected_cost, 'alpha': sol.alpha,
        'ms_per_iteration': sol.ms_per_iteration,
        'rollouts': args.rollouts, 'seed': args.seed, 'prior_seed': args.prior_seed,
        'smooth_terminal': chosen.smooth_terminal, 'alpha0': solver.alpha0,
        'alpha_adaptive': chosen.alpha_adaptive, 'alpha_damping': chosen.alpha_damping,
        'alpha_max': chosen.alpha_max, 'schedule': chosen.schedule,
        'input_bounds': chosen.input_bounds,
        'schedule_kept': sol.extras.get('schedule', {}).get('kept', chosen.schedule),
        'rollout_cost_p10': p10, 'rollout_cost_p50': p50, 'rollout_cost_p90': p90,
        'noiseless_rollout_cost': float(noiseless.costs[0]),
    }
    if k is not None:
        result.update({
            'final_cos_theta': float(np.cos(sol.state_mean[-1, k])),
            'noiseless_rollout_cos_theta': float(np.cos(noiseless.states[0, -1, k])),
            'success_rate': float(np.mean(np.cos(rolls.states[:, -1, k]) > 0.95))})
    draws = []
    if args.prior_seeds > 1:
        others = [k for k in range(args.prior_seeds) if k != args.prior_seed]
        solved = {d.prior_seed: d for d in prior_draws.solve_draws(
            args.task, others, iterations, chosen.values(), args.rollouts, args.seed,
            args.execute == 'expert', tasks.parse_task_args(args.task_args))}
        solved[args.prior_seed] = prior_draws.Draw(args.prior_seed, (p10, p50, p90),
                                                   result.get('final_cos_theta', math.nan))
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
    upright = f"  cos(theta_H) = {result['final_cos_theta']:.4f}" if k is not None else ''
    print(f"  posterior x_H = {np.round(sol.state_mean[-1], 4).tolist()}{upright}")
    print(f"  expected cost {sol.expected_cost:.1f}, alpha {sol.alpha:.4g}")
    print(f"  {args.rollouts} rollouts ({args.execute} policy, seed {args.seed}): cost "
          f"p10/p50/p90 = {p10 / 1e3:.2f} / {p50 / 1e3:.2f} / {p90 / 1e3:.2f} x1e3"
          + (f", success {100 * result['success_rate']:.0f} %" if k is not None else ''))
    if draws:
        print(f'  over the input-prior draws 0..{len(draws) - 1} (same rollouts), x1e3:')
        for d in draws:
            print(f'    prior seed {d.prior_seed}: p10/p50/p90 = '
                  + ' / '.join(f'{v / 1e3:.2f}' for v in d.percentiles))
        for key, values in result['prior_spread'].items():
            print(f'    {key:>6}: ' + ' / '.join(f'{v / 1e3:.2f}' for v in values))
    return 0
