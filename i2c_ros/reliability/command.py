"""``i2c-ros reliability PART``: the reliability harness (:mod:`i2c_ros.reliability`).

Parts: ``soak`` (``--duration`` seconds of the cartpole closed loop at 250 Hz, recording),
``faults`` (SIGSTOP and SIGKILL of the planner, SIGKILL of the simulator while
recording), ``twohosts`` (planner and simulator in two network namespaces over a lossy
link; needs root), ``fuzz`` (generated states and parameter sets into a running loop,
mutated bags into ``analyze`` and ``replay``), ``goals`` (bad goals into a UR5 loop
holding a good one), or ``all`` in that order. Progress goes to
stderr; each part writes ``<results>/reliability/<part>.json`` and rebuilds
``<results>/reliability.md``. Exit code 1 when a check fails.
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from i2c_ros.ros.processes import DomainLock

HELP = 'reliability harness: soak, process faults, two hosts over a lossy link, fuzzing'
QUICK: dict[str, Any] = {'soak_s': 10.0, 'soak_task': 'pendulum', 'settle_s': 6.0, 'link_s': 6.0,
         'states': 300, 'param_sets': 20, 'mutants': 30, 'replays': 3,
                         'goals': 60}
"""The sizes of ``--quick`` (the test suite's smoke runs)."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``reliability``."""
    parser.add_argument('part', choices=('soak', 'faults', 'twohosts', 'fuzz', 'goals', 'all'))
    parser.add_argument('--duration', type=float, default=1800.0,
                        help='soak: seconds of closed loop (default 1800)')
    parser.add_argument('--soak-task', default='cartpole', help='soak: task (default cartpole)')
    parser.add_argument('--link-duration', type=float, default=20.0,
                        help='twohosts: seconds of closed loop per link condition (default 20)')
    parser.add_argument('--states', type=int, default=5000, help='fuzz: generated states')
    parser.add_argument('--param-sets', type=int, default=300, help='fuzz: parameter sets')
    parser.add_argument('--mutants', type=int, default=1000, help='fuzz: mutated bags')
    parser.add_argument('--replays', type=int, default=100,
                        help='fuzz: how many of the mutated bags also go through replay')
    parser.add_argument('--goals', type=int, default=500, help='goals: bad goals')
    parser.add_argument('--seed', type=int, default=0, help='fuzz, goals: seed')
    parser.add_argument('--quick', action='store_true',
                        help='smoke sizes: a 10-s pendulum soak, short faults, two link '
                        'conditions of 6 s, 300 states, 20 parameter sets, 30 mutants, '
                        '60 bad goals')
    parser.add_argument('--results', default='docs/results', metavar='DIR',
                        help='where reliability.md and reliability/*.json go '
                        '(default docs/results)')
    parser.add_argument('--work', default=None, metavar='DIR',
                        help='bags and logs (default: a new temporary directory)')
    parser.add_argument('--domain-id', type=int, default=None,
                        help='ROS_DOMAIN_ID (default: a free one from 100-230, locked)')


def _run_part(part: str, args: argparse.Namespace, work: Path, domain: int) -> dict[str, Any]:
    quick = QUICK if args.quick else None
    if part == 'soak':
        from i2c_ros.reliability.soak import run_soak
        return run_soak(quick['soak_s'] if quick else args.duration, work / 'soak', domain,
                        quick['soak_task'] if quick else args.soak_task)
    if part == 'faults':
        from i2c_ros.reliability.faults import run_faults
        return run_faults(work / 'faults', domain, settle_s=quick['settle_s'] if quick else 10.0)
    if part == 'twohosts':
        from i2c_ros.reliability.twohosts import CONDITIONS, run_twohosts
        conditions = (CONDITIONS[0], CONDITIONS[2]) if quick else CONDITIONS
        return run_twohosts(work / 'twohosts', domain, duration_s=quick['link_s'] if quick
                            else args.link_duration, conditions=conditions)
    if part == 'goals':
        from i2c_ros.reliability.goals import run_goals
        return run_goals(work / 'goals', domain, count=quick['goals'] if quick else args.goals,
                         settle_s=quick['settle_s'] if quick else 8.0, seed=args.seed)
    from i2c_ros.reliability.fuzz import run_fuzz
    sizes: dict[str, Any] = quick or {'states': args.states, 'param_sets': args.param_sets,
                      'mutants': args.mutants, 'replays': args.replays, 'settle_s': 8.0}
    return run_fuzz(work / 'fuzz', domain, states=int(sizes['states']),
                    param_sets=int(sizes['param_sets']), mutant_count=int(sizes['mutants']),
                    replays=int(sizes['replays']), settle_s=float(sizes['settle_s']),
                    seed=args.seed)


def run(args: argparse.Namespace) -> int:
    """Run the part(s), write the results, print the checks."""
    from i2c_ros.reliability import report

    if args.duration <= 0 or args.link_duration <= 0:
        raise ValueError('--duration and --link-duration must be positive')
    results = Path(args.results)
    (results / 'reliability').mkdir(parents=True, exist_ok=True)
    work = Path(args.work or tempfile.mkdtemp(prefix='i2c-ros-reliability-'))
    parts = report.PARTS if args.part == 'all' else (args.part,)
    failed = 0
    print(f'reliability: {", ".join(parts)}; bags and logs in {work}', file=sys.stderr)
    with DomainLock(args.domain_id) as domain:
        for part in parts:
            started = time.time()
            figures = _run_part(part, args, work, domain.domain_id)
            figures['meta'] = report.meta(started)
            (results / 'reliability' / f'{part}.json').write_text(
                json.dumps(figures, indent=1, default=str))
            for text, ok in report.checks(part, figures):
                failed += not ok
                print(f"{part}: {'pass' if ok else 'FAIL'}: {text}")
    print(f'wrote {report.write(results)}')
    return 1 if failed else 0
