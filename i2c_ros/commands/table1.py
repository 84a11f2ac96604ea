"""``i2c-ros table1``: reproduce the paper's Table 1 (method section 8) on every core."""
from __future__ import annotations

import argparse
import json
import shlex
import sys
from pathlib import Path

from i2c_ros.commands import CommandError

HELP = ('reproduce Table 1: i2c (six settings), T-PFC, iLQR and GPS on the pendulum and '
        'cartpole, 100 rollouts each (costs x1e3)')


def _names(text: str) -> list[str]:
    return [part.strip() for part in text.split(',') if part.strip()]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``table1``."""
    from i2c_ros.evaluation import protocol

    parser.add_argument('--rollouts', type=int, default=None,
                        help=f'rollouts per controller (default {protocol.ROLLOUTS}, '
                        '10 with --quick)')
    parser.add_argument('--tasks', default=','.join(protocol.TASKS),
                        help='comma-separated tasks (default: pendulum,cartpole)')
    parser.add_argument('--columns', default=','.join(protocol.ALL_COLUMNS),
                        help='comma-separated columns (default: the nine and '
                        'i2c_CE_E_linear)')
    parser.add_argument('--seed', type=int, default=protocol.ROLLOUT_SEED,
                        help='rollout noise seed, the same for every column')
    parser.add_argument('--out', default=None,
                        help='directory for table1.md, table1.csv, table1.png (default: '
                        'table1-results, or table1-quick with --quick, in the current '
                        'directory; printed before the run)')
    parser.add_argument('--workers', type=int, default=None,
                        help='worker processes (default: every core)')
    parser.add_argument('--quick', action='store_true',
                        help='smoke test: short horizons, few iterations, 10 rollouts')
    parser.add_argument('--draws', type=int, default=None,
                        help='input-prior draws (task seeds 0..N-1); every cell is also '
                        'reported as the median over them with the range, in '
                        'table1_draws.md/csv (default 10, 1 with --quick)')
    parser.add_argument('--address', default=None,
                        help='run the sweep on the Ray cluster at this address (\'local\' '
                        'starts one; needs the optional extra ray); default: a local '
                        'process pool')
    parser.add_argument('--json', action='store_true',
                        help='print {task: {column: {p10, p50, p90, success_rate}}} for '
                        'the nine columns (percentiles x1e3)')


def run(args: argparse.Namespace) -> int:
    """Run the table, write the files, print the table (or JSON) and the run time."""
    from i2c_ros.evaluation import protocol, table1

    task_names, columns = _names(args.tasks), _names(args.columns)
    try:
        protocol.check_names(task_names, columns)
    except ValueError as err:
        raise CommandError(str(err)) from None
    if args.workers is not None and args.workers < 1:
        raise CommandError('--workers must be >= 1')
    if args.quick:
        settings = protocol.Settings.quick_settings(
            rollouts=10 if args.rollouts is None else args.rollouts, seed=args.seed)
    else:
        settings = protocol.Settings(
            rollouts=protocol.ROLLOUTS if args.rollouts is None else args.rollouts,
            seed=args.seed)
    try:
        settings.validate()
    except ValueError as err:
        raise CommandError(f'--{err}') from None
    out = Path(args.out or ('table1-quick' if args.quick else 'table1-results'))
    print(f"table1: {'quick run (not the protocol), ' if args.quick else ''}writing to "
          f'{out.resolve()}', file=sys.stderr)
    if out.exists() and not out.is_dir():
        raise CommandError(f'--out {out} is not a directory')
    command = shlex.join(['i2c-ros', 'table1', *sys.argv[2:]]) \
        if len(sys.argv) > 1 and sys.argv[1] == 'table1' else ''
    draws = (1 if args.quick else 10) if args.draws is None else args.draws
    if draws < 1:
        raise CommandError('--draws must be >= 1')
    if draws == 1 and args.address is None:
        table = table1.run_table(task_names, columns, settings, workers=args.workers,
                                 command=command)
        paths = table1.write(table, out)
        summary: dict = table.summary()
    else:
        from i2c_ros.evaluation import draws_table

        try:
            many = draws_table.run_draws(task_names, columns, settings, draws,
                                         workers=args.workers, command=command,
                                         address=args.address)
        except RuntimeError as err:
            raise CommandError(str(err)) from None
        table = table1.Table(many.results[0], settings, many.seconds, many.workers, command,
                             table1.machine_info())
        paths = {**table1.write(table, out),
                 **{f'draws_{k}': v for k, v in draws_table.write(many, out).items()}}
        summary = many.summary()
    if args.json:
        print(json.dumps(summary))
    else:
        print(table1.markdown(table))
    print(f'table1: {table.seconds:.1f} s with {table.workers} workers; wrote '
          + ', '.join(str(p) for p in paths.values()), file=sys.stderr)
    return 0
