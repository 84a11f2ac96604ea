"""Ablations of the expert-mode changes over input-prior draws.

Run as ``python -m i2c_ros.evaluation.ablation``.

For one task, a set of solver options and draws (task seeds), the protocol of method
section 8 (100 rollouts, rollout seed 0, the protocol noise) with the (CE, E) solution
executed both ways: the linear controller and the expert controller with the solver's
run-time gate. Prints one line per draw and the median over the draws (docs/results/claim.md
quotes these lines with their commands)::

    python -m i2c_ros.evaluation.ablation --task cartpole --draws 0-9 --schedule expert \
        --execution-gate posterior --per-step
"""
from __future__ import annotations

import argparse
import json
from typing import Any

import numpy as np

from i2c_ros import tasks
from i2c_ros.evaluation.protocol import GATE_P, ITERATIONS
from i2c_ros.evaluation.rollouts import rollout
from i2c_ros.solver.i2c import I2C
from i2c_ros.solver.options import OPTIONS


def _draws(text: str) -> list[int]:
    lo, _, hi = text.partition('-')
    return list(range(int(lo), int(hi or lo) + 1))


def run(task: str, draws: list[int], options: dict[str, Any], check_seed: int | None = None
        ) -> list[list[float]]:
    """Per draw: linear p10, p90, expert p10, p90 (x1e3), expert gate-inside share.

    With ``check_seed``, one more column: the expert p90 on 100 rollouts of another
    rollout seed, which tells a robust policy from one whose p90 depends on the noise draw.
    """
    rows = []
    for seed in draws:
        problem = tasks.make(task, seed=seed)
        sol = I2C(problem, inference='cubature', certainty_equivalent=True, gate_probability=GATE_P,
                  **options).solve(iterations=ITERATIONS[task])
        lin = rollout(problem, sol.policy.gated(False), n=100, seed=0)
        exp = rollout(problem, sol.policy.gated(True, GATE_P), n=100, seed=0)
        row = [*np.percentile(lin.costs, [10, 90]) / 1e3,
               *np.percentile(exp.costs, [10, 90]) / 1e3, float(exp.inside.mean())]
        check = ''
        if check_seed is not None:
            other = rollout(problem, sol.policy.gated(True, GATE_P), n=100, seed=check_seed)
            row.append(float(np.percentile(other.costs, 90)) / 1e3)
            check = f', expert p90 {row[-1]:.2f} at rollout seed {check_seed}'
        rows.append(row)
        kept = sol.extras.get('schedule', {}).get('kept', '')
        print(f'draw {seed}: linear {row[0]:.2f} / {row[1]:.2f}, expert {row[2]:.2f} / '
              f'{row[3]:.2f}, inside {100 * row[4]:.1f} %{check} {kept}', flush=True)
    return rows


def main(argv: list[str] | None = None) -> None:
    """Parse the flags, run, print the medians (and JSON with ``--json``)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--task', choices=sorted(ITERATIONS), required=True)
    parser.add_argument('--draws', default='0-9', help='task seeds, e.g. 0-9 or 10-19')
    parser.add_argument('--schedule', choices=OPTIONS['schedule'].choices,
                        default=OPTIONS['schedule'].default)
    parser.add_argument('--execution-gate', choices=OPTIONS['execution_gate'].choices,
                        default=OPTIONS['execution_gate'].default)
    parser.add_argument('--per-step', action='store_true',
                        help='p per step (the paper) instead of per trajectory')
    parser.add_argument('--open-loop-iterations', type=int,
                        default=OPTIONS['open_loop_iterations'].default)
    parser.add_argument('--tempered-prior-scale', type=float,
                        default=OPTIONS['tempered_prior_scale'].default)
    parser.add_argument('--alpha', type=float, default=OPTIONS['alpha'].default,
                        help="initial alpha; 0 means the task's")
    parser.add_argument('--check-seed', type=int, default=None,
                        help='also report the expert p90 at this rollout seed')
    parser.add_argument('--json', action='store_true')
    a = parser.parse_args(argv)
    options = {'schedule': a.schedule, 'execution_gate': a.execution_gate,
               'gate_per_trajectory': not a.per_step,
               'open_loop_iterations': a.open_loop_iterations,
               'tempered_prior_scale': a.tempered_prior_scale}
    if a.alpha > 0.0:
        options['alpha'] = a.alpha
    rows = np.array(run(a.task, _draws(a.draws), options, a.check_seed))
    med = np.median(rows, axis=0)
    print(f'median over draws {a.draws}: linear {med[0]:.2f} / {med[1]:.2f}, expert '
          f'{med[2]:.2f} / {med[3]:.2f}, inside {100 * med[4]:.1f} %; max expert p90 '
          f'{rows[:, 3].max():.2f}; p10 <= 12.85 on {int((rows[:, 2] <= 12.85).sum())} draws'
          + (f'; p90 at the check seed {med[5]:.2f}' if a.check_seed is not None else ''))
    if a.json:
        print(json.dumps({'options': options, 'median': med.tolist(), 'rows': rows.tolist()}))


if __name__ == '__main__':
    from i2c_ros.numerics import jit

    jit.setup()  # entry points set numba up explicitly (i2c_ros.numerics.jit)
    main()
