"""``i2c-ros bench``: solver speed against the authors' code (method section 9).

Medians of ms per EM iteration (pendulum and cartpole, cubature and linearisation), the
warm-started replanning cycle of each shipped config, the time of one command, and the
scaling curves against the horizon and the state dimension (see
:mod:`i2c_ros.evaluation.benchmarks`). ``--json`` prints one object with the keys
``pendulum_cubature_ms_per_iter``, ``cartpole_cubature_ms_per_iter``,
``pendulum_linearize_ms_per_iter``, ``cartpole_linearize_ms_per_iter``,
``pendulum_replan_ms``, ``cartpole_replan_ms``, ``act_us`` and details.
"""
from __future__ import annotations

import argparse
import json
import sys

HELP = 'benchmark the solver: ms per EM iteration, replanning cycle, command time, scaling'
MIN_RUNS = 20


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``bench``."""
    parser.add_argument('--runs', type=int, default=None,
                        help=f'repetitions per figure (default {MIN_RUNS}, --quick: 3)')
    parser.add_argument('--quick', action='store_true',
                        help='few runs, few iterations and small curves (a smoke test)')
    parser.add_argument('--json', action='store_true', help='print one JSON object')


def run(args: argparse.Namespace) -> int:
    """Run the benchmarks and print a table (or JSON)."""
    from i2c_ros.evaluation import bench_report, benchmarks

    runs = args.runs if args.runs is not None else (3 if args.quick else MIN_RUNS)
    if runs < 1:
        raise ValueError('--runs must be >= 1')
    settings = benchmarks.Settings.quick(runs) if args.quick else benchmarks.Settings(
        runs=runs)

    def progress(text: str) -> None:
        if not args.json:
            print(f'  measuring {text} ...', file=sys.stderr, flush=True)

    result = benchmarks.run(settings, progress)
    if args.json:
        print(json.dumps(result))
    else:
        print(bench_report.format_report(result))
    return 0
