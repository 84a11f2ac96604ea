"""The sweep over the example arms: whether each one plans its reach (method sections 2-5, 7).

For every arm of :data:`~i2c_ros.tasks.robots.arms.ARMS` (the reach of the shipped UR5
task on that arm, :func:`~i2c_ros.tasks.robots.arms.arm_reach`): a cold offline solve
(``I2C(task, ...)``, the solver options' defaults unless given), then the time-varying
linear policy ``u = clip(k_t + K_t x)`` rolled out on the noise-free model from ``x0``.
Reported per arm: whether it reached (the tool frame's final error on that rollout below
:data:`REACHED` m), the final error, the ms per EM iteration (one EM pass per iteration,
schedule ``expert``, as the bench's keys) and, when the solve failed, its one-line reason.

With ``--dds`` each arm's reach also runs through the closed-loop demo over DDS, as a
user's URDF would (:func:`demo_one`: ``i2c-ros demo --task urdf --task-args JSON``, the
URDF defaults, no config file), and the row gains ``dds_reached``, ``dds_final_error`` (m,
at the last recorded state), ``dds_replan_hz`` and ``dds_commands`` / ``dds_states``.

``python -m i2c_ros.evaluation.robot_sweep [--arms ur5,panda] [--inference linearize]
[--dds [--duration S]]`` prints the table (``--json``: one JSON object).
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from i2c_ros.evaluation.benchmarks import median, ms_per_iteration
from i2c_ros.solver.constants import SolverError
from i2c_ros.solver.i2c import I2C
from i2c_ros.solver.policy import Policy
from i2c_ros.tasks import Task, TaskError
from i2c_ros.tasks.outcome import position_error
from i2c_ros.tasks.robots.arms import ARMS, arm_reach, arm_reach_args

REACHED = 0.02  # m
ITERATIONS = 100
DEMO_S = 8.0
"""Seconds of closed loop of :func:`demo_one`."""


def rollout(task: Task, policy: Policy, x0: np.ndarray) -> np.ndarray:
    """States ``(H + 1, nx)`` of the linear policy on the noise-free model from ``x0``."""
    xs = np.empty((policy.horizon + 1, task.nx))
    xs[0] = x0
    for t in range(policy.horizon):
        u = task.clip(policy.k[t] + policy.K[t] @ xs[t])
        xs[t + 1] = task.dynamics(xs[t][None], u[None])[0]
    return xs


def final_error(task: Task, xs: np.ndarray) -> float:
    """Distance of the tool frame at the last state from the task's target (m)."""
    return float(position_error(task, xs[-1:])[0])


def sweep_one(name: str, iterations: int = ITERATIONS, timing_runs: int = 3,
              timing_iterations: int = 20, task_args: dict[str, Any] | None = None,
              **options: Any) -> dict[str, Any]:
    """One arm's row (module docstring); ``options``: ``SolverOptions`` fields for ``I2C``."""
    row: dict[str, Any] = {'arm': name}
    try:
        task = arm_reach(name, **(task_args or {}))
    except TaskError as error:
        return {**row, 'reached': False, 'error': str(error)}
    row.update(nx=task.nx, nu=task.nu, planned=list(task.joint_names),
               locked=list(task.locked_joints))
    start = time.perf_counter()
    try:
        sol = I2C(task, **options).solve(iterations=iterations)
    except SolverError as error:
        return {**row, 'reached': False, 'error': str(error),
                'solve_s': time.perf_counter() - start}
    row['solve_s'] = time.perf_counter() - start
    xs = rollout(task, sol.policy, task.x0)
    distance = final_error(task, xs) if np.all(np.isfinite(xs)) else float('inf')
    row.update(reached=bool(distance < REACHED), final_error=distance)
    if timing_runs > 0:
        inference = options.get('inference', 'cubature')
        try:
            row['ms_per_iter'] = median(ms_per_iteration(task, inference, timing_runs,
                                                         timing_iterations))
        except SolverError as failure:
            row['timing_error'] = str(failure)
    return row


def demo_one(name: str, duration: float = DEMO_S) -> dict[str, Any]:
    """Arm ``name``'s reach through ``i2c-ros demo`` over DDS (module docstring).

    The demo runs in its own process on a domain it picks; its bag goes to a temporary
    directory. A demo that fails gives ``dds_error``, its last line of output.
    """
    with tempfile.TemporaryDirectory(prefix='i2c_ros-sweep-') as tmp:
        cmd = [sys.executable, '-m', 'i2c_ros.cli', 'demo', '--task', 'urdf', '--task-args',
               json.dumps(arm_reach_args(name)), '--duration', f'{duration:g}', '--json',
               '--no-report', '--bag', str(Path(tmp) / f'{name}.mcap')]
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=duration + 300)
    try:
        result = json.loads(out.stdout)
    except ValueError:
        lines = (out.stderr or out.stdout).strip().splitlines()
        return {'dds_reached': False, 'dds_error': lines[-1] if lines else f'exit {out.returncode}'}
    return {'dds_reached': bool(result.get('reached')),
            'dds_final_error': result.get('final_position_error_m'),
            'dds_replan_hz': result.get('replan_hz'), 'dds_states': result.get('states'),
            'dds_commands': result.get('commands')}


def sweep(names: Sequence[str] = tuple(ARMS), **kwargs: Any) -> list[dict[str, Any]]:
    """The rows of ``names`` (:func:`sweep_one` with the same arguments)."""
    return [sweep_one(name, **kwargs) for name in names]


def format_table(rows: Sequence[dict[str, Any]]) -> str:
    """The rows as a Markdown table (the DDS columns where the rows have them)."""
    dds = any('dds_reached' in r or 'dds_error' in r for r in rows)
    head = '| arm | planned (locked) | reached | final error (m) | ms / EM iteration |'
    rule = '|---|---|---|---|---|'
    if dds:
        head += ' demo over DDS: reached | final error (m) | replan rate (Hz) |'
        rule += '---|---|---|'
    lines = [head, rule]
    for r in rows:
        planned = f"{r.get('nu', '?')} ({len(r.get('locked', []))})"
        err = f"{r['final_error']:.4f}" if 'final_error' in r else r.get('error', '')
        ms = f"{r['ms_per_iter']:.2f}" if 'ms_per_iter' in r else '-'
        line = (f"| {r['arm']} | {planned} | {'yes' if r['reached'] else 'no'} "
                f"| {err} | {ms} |")
        if dds:
            final = r.get('dds_final_error')
            hz = r.get('dds_replan_hz')
            line += (f" {'yes' if r.get('dds_reached') else 'no'} "
                     f"| {f'{final:.4f}' if final is not None else r.get('dds_error', '-')} "
                     f"| {f'{hz:.1f}' if hz is not None else '-'} |")
        lines.append(line)
    return '\n'.join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Command line (module docstring); exit status 1 when an arm did not reach."""
    parser = argparse.ArgumentParser(prog='python -m i2c_ros.evaluation.robot_sweep',
                                     description=__doc__.splitlines()[0])
    parser.add_argument('--arms', default=','.join(ARMS))
    parser.add_argument('--inference', default='linearize',
                        choices=('linearize', 'cubature', 'unscented'))
    parser.add_argument('--mode', default=None, choices=('open_loop', 'feedback', 'expert'))
    parser.add_argument('--iterations', type=int, default=ITERATIONS)
    parser.add_argument('--timing-runs', type=int, default=3)
    parser.add_argument('--dds', action='store_true',
                        help='also run each reach through the closed-loop demo over DDS')
    parser.add_argument('--duration', type=float, default=DEMO_S,
                        help='seconds of closed loop of each demo (with --dds)')
    parser.add_argument('--json', action='store_true')
    args = parser.parse_args(argv)
    options: dict[str, Any] = {'inference': args.inference}
    if args.mode:
        options['mode'] = args.mode
    rows = sweep([a for a in args.arms.split(',') if a], iterations=args.iterations,
                 timing_runs=args.timing_runs, **options)
    if args.dds:
        for row in rows:
            row.update(demo_one(row['arm'], args.duration))
    print(json.dumps(rows, indent=1) if args.json else format_table(rows))
    ok = all(r['reached'] and (not args.dds or r.get('dds_reached')) for r in rows)
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
