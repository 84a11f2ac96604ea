"""``i2c-ros demo``: the closed loop, simulator and planner as two processes over DDS.

Starts ``planner_node`` (waits until it has warmed up) and ``simulator_node`` with the
shipped config on a private ``ROS_DOMAIN_ID`` with localhost-only discovery (a locked id,
:mod:`i2c_ros.processes`), runs for the duration, stops both with SIGINT, reads the
recorded MCAP bag and prints a summary.

Latencies: ``command_latency_ms_*`` is the planner's own measure, state received (the DDS
receive timestamp) to command published, over its last 2000 commands (issue definition);
``round_trip_ms_*`` is the bag's: the command's record time at the simulator minus the
stamp of the state it answers (two DDS hops and the simulator's executor included).
"""
from __future__ import annotations

import argparse
import json
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from i2c_ros import names
from i2c_ros.commands import CommandError, add_task_arguments
from i2c_ros.processes import ChildProcesses, DomainLock, private_ros_env
from i2c_ros.resources import config_path

HELP = 'run the closed-loop demo (planner + stochastic simulator over DDS) and summarise it'
READY_TIMEOUT_S = 300.0
STOP_SEQUENCE = ((signal.SIGINT, 15.0), (signal.SIGKILL, 5.0))
"""How the nodes are stopped: SIGINT (they finalise the bag), SIGKILL after 15 s."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``demo``."""
    add_task_arguments(parser, 'pendulum', 'pendulum; both nodes get it')
    parser.add_argument('--config', default=None, metavar='YAML',
                        help='parameter file of both nodes (default: the shipped '
                        'config/<task>.yaml of a built-in, none for other tasks)')
    parser.add_argument('--duration', type=float, default=10.0, help='seconds of closed loop')
    parser.add_argument('--bag', default=None, help='MCAP path (default bags/<task>-<UTC>.mcap)')
    parser.add_argument('--domain-id', type=int, default=None,
                        help='ROS_DOMAIN_ID (default: a free one from 100-230, locked while '
                             'the demo runs)')
    parser.add_argument('--param', action='append', default=[], metavar='NODE:NAME:=VALUE',
                        help='extra parameter, e.g. planner_node:iterations_per_replan:=5')
    parser.add_argument('--json', action='store_true', help='print one JSON object')


def ros_env(domain_id: int) -> dict[str, str]:
    """The environment of the nodes: the private graph ``domain_id``, Fast DDS by default."""
    env = private_ros_env(domain_id)
    env.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
    env['PYTHONUNBUFFERED'] = '1'
    return env


def node_command(module: str, params_file: Path | None, extra: list[str]) -> list[str]:
    """The command line of one of our nodes with a parameter file and overrides."""
    cmd = [sys.executable, '-m', f'i2c_ros.ros.{module}', '--ros-args']
    if params_file is not None:
        cmd += ['--params-file', str(params_file)]
    for p in extra:
        cmd += ['-p', p]
    return cmd


def failure_reason(log: Path) -> str:
    """The node's own last ``[FATAL]``/``[ERROR]`` line, else its last line (or '')."""
    try:
        lines = [ln.strip() for ln in log.read_text(errors='replace').splitlines() if ln.strip()]
    except OSError:
        return ''
    for line in reversed(lines):
        if '[FATAL]' in line or '[ERROR]' in line:
            return line.split(']: ', 1)[-1]
    return lines[-1] if lines else ''


def _exited(name: str, proc: subprocess.Popen[bytes], log: Path) -> CommandError:
    reason = failure_reason(log)
    return CommandError(f'{name} exited early ({proc.returncode})'
                        + (f': {reason}' if reason else '') + f'; log: {log}')


def _wait_for(proc: subprocess.Popen[bytes], log: Path, text: str, timeout: float) -> None:
    """Wait until ``text`` appears in a node's log (it exits or times out: CommandError)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise _exited(log.stem, proc, log)
        if text in log.read_text(errors='replace'):
            return
        time.sleep(0.05)
    raise CommandError(f'{log.stem}: no {text!r} after {timeout:.0f} s; see {log}')


def task_parameters(task: str, task_args: str) -> list[str]:
    """``task`` and ``task_args`` as ``-p`` overrides (YAML-quoted, so they stay strings)."""
    quoted = [f'task:={task}']
    if task_args:
        quoted.append("task_args:='" + task_args.replace("'", "''") + "'")
    return quoted


def run_closed_loop(task: str, duration: float, bag: Path, domain_id: int,
                    params: list[str], log_dir: Path, config: Path | None = None,
                    task_args: str = '') -> dict[str, int | None]:
    """Run both nodes; returns their exit codes. The bag is finalised on return."""
    cfg = config
    by_node: dict[str, list[str]] = {names.PLANNER_NODE: task_parameters(task, task_args),
                                     names.SIMULATOR_NODE: task_parameters(task, task_args)}
    for p in params:
        node, _, rest = p.partition(':')
        if node not in by_node or ':=' not in rest:
            raise CommandError(f'bad --param {p!r}; use NODE:NAME:=VALUE')
        by_node[node].append(rest)
    children = ChildProcesses(log_dir, env=ros_env(domain_id), stop_sequence=STOP_SEQUENCE)
    try:
        planner = children.start(
            node_command(names.PLANNER_NODE, cfg, by_node[names.PLANNER_NODE]),
            names.PLANNER_NODE)
        _wait_for(planner, children.log_path(planner), 'ready', READY_TIMEOUT_S)
        simulator = children.start(
            node_command(names.SIMULATOR_NODE, cfg,
                         [f'bag_path:={bag}', 'wait_for_planner:=true',
                          *by_node[names.SIMULATOR_NODE]]),
            names.SIMULATOR_NODE)
        _wait_for(simulator, children.log_path(simulator), 'planner matched', READY_TIMEOUT_S)
        end = time.monotonic() + duration
        while time.monotonic() < end:
            for name, proc in ((names.PLANNER_NODE, planner), (names.SIMULATOR_NODE, simulator)):
                if proc.poll() is not None:
                    raise _exited(name, proc, children.log_path(proc))
            time.sleep(0.05)
    finally:
        codes = children.stop_all()
    return codes


def _number(text: Any) -> float | None:
    try:
        value = float(text)
    except (TypeError, ValueError):
        return None
    return value if np.isfinite(value) else None


def summarise(task: str, duration: float, bag: Path, task_args: str = '') -> dict[str, object]:
    """The demo's summary from the recorded bag (:mod:`i2c_ros.bag.analyze`).

    ``upright`` and ``time_to_upright_s`` only for tasks with an upright angle.
    """
    from i2c_ros.bag.analyze import analyze_bag, wrap_angle

    analysis = analyze_bag(bag, task_name=task, task_args=task_args)  # the user's, not the bag's
    s, series = analysis.summary, analysis.series
    upright: bool | None = None
    if series.states.size and series.angle_index is not None:
        t = series.state_t
        last = t >= t[-1] - 1.0
        theta = np.array([wrap_angle(v) for v in series.states[last, series.angle_index]])
        upright = bool(t[-1] - t[0] >= 1.0 and np.all(np.abs(theta) < 0.2))
    replan_hz = s.get('replan_hz')
    topics = {k.lstrip('/'): v for k, v in s.get('topics', {}).items()}
    planner = s.get('planner_status') or {}
    simulator = s.get('simulator_status') or {}
    swing_up: dict[str, object] = {} if upright is None else {
        'upright': upright, 'time_to_upright_s': s.get('time_to_upright_s')}
    final = series.states[-1].tolist() if series.states.size else None
    return {
        'task': task, 'duration_s': duration, **swing_up, 'final_state': final,
        'cost': s.get('cost'),
        'replan_hz': replan_hz, 'solve_ms_p50': s.get('solve_ms_p50'),
        'solve_ms_p99': s.get('solve_ms_p99'),
        'command_latency_ms_p50': _number(planner.get(names.COMMAND_LATENCY_MS_P50)),
        'command_latency_ms_p99': _number(planner.get(names.COMMAND_LATENCY_MS_P99)),
        'round_trip_ms_p50': s.get('command_latency_ms_p50'),
        'round_trip_ms_p99': s.get('command_latency_ms_p99'),
        'states': topics.get(names.STATE_TOPIC, {}).get('count', 0),
        'commands': topics.get(names.COMMAND_TOPIC, {}).get('count', 0),
        'rejected_messages': int(s.get('rejected_states') or 0)
        + int(simulator.get(names.REJECTED_COMMANDS, 0) or 0),
        'overruns': s.get('overruns'), 'bag': str(bag),
    }


def run(args: argparse.Namespace) -> int:
    """Run the demo and print the summary."""
    if args.duration <= 0:
        raise ValueError('--duration must be positive')
    from i2c_ros import tasks

    task = tasks.make(args.task, args.task_args or None)
    config = Path(args.config) if args.config else (
        config_path(args.task) if args.task in tasks.BUILTIN else None)
    if config is not None and not config.is_file():
        raise CommandError(f'no parameter file {config}')
    stamp = datetime.now(timezone.utc).strftime('%Y%m%dT%H%M%SZ')
    bag = Path(args.bag or f'bags/{task.name}-{stamp}.mcap').resolve()
    bag.parent.mkdir(parents=True, exist_ok=True)
    if bag.exists():
        raise CommandError(f'{bag} exists; choose another --bag')
    log_dir = Path(tempfile.mkdtemp(prefix='i2c-ros-demo-'))
    with DomainLock(args.domain_id) as domain:
        if not args.json:
            print(f'demo: {args.task} for {args.duration:.0f} s on ROS_DOMAIN_ID '
                  f'{domain.domain_id}; starting the planner (compiles and solves cold, '
                  f'logs in {log_dir}) ...', file=sys.stderr)
        codes = run_closed_loop(args.task, args.duration, bag, domain.domain_id, args.param,
                                log_dir, config, args.task_args)
    result = summarise(args.task, args.duration, bag, args.task_args)
    result['exit_codes'] = codes
    ok = all(c == 0 for c in codes.values())
    if ok:
        shutil.rmtree(log_dir, ignore_errors=True)
    if args.json:
        print(json.dumps(result))
    else:
        print(format_summary(result))
    return 0 if ok else 1


UNITS = {'duration_s': ('s', 1), 'time_to_upright_s': ('s', 2), 'cost': ('', 1),
         'replan_hz': ('Hz', 1), 'solve_ms_p50': ('ms', 2), 'solve_ms_p99': ('ms', 2),
         'command_latency_ms_p50': ('ms', 2), 'command_latency_ms_p99': ('ms', 2),
         'round_trip_ms_p50': ('ms', 2), 'round_trip_ms_p99': ('ms', 2)}


def format_summary(result: dict[str, Any]) -> str:
    """The summary as aligned lines with units and sensible rounding."""
    lines = []
    for key, value in result.items():
        unit, digits = UNITS.get(key, ('', None))
        if isinstance(value, float) and digits is not None:
            text = f'{value:.{digits}f}' + (f' {unit}' if unit else '')
        elif isinstance(value, list) and all(isinstance(v, float) for v in value):
            text = '[' + ', '.join(f'{v:.3f}' for v in value) + ']'
        elif isinstance(value, dict):
            text = ', '.join(f'{k} {v}' for k, v in value.items())
        else:
            text = 'n/a' if value is None else str(value)
        lines.append(f"{key.replace('_', ' '):>24}: {text}")
    return '\n'.join(lines)
