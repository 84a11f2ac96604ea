"""``i2c-ros demo``: the closed loop, simulator and planner as two processes over DDS.

Starts ``planner_node`` (waits until it has warmed up) and ``simulator_node`` with the
shipped config on a private ``ROS_DOMAIN_ID`` with localhost-only discovery (a locked id,
:mod:`i2c_ros.processes`), runs for the duration, stops both with SIGINT, reads the
recorded MCAP bag and prints a summary.

Latencies: ``command_latency_ms_*`` is the planner's own measure, state received (the DDS
receive timestamp) to command published, over its last 2000 commands (issue definition);
``round_trip_ms_*`` is the bag's: the command's record time at the simulator minus the
stamp of the state it answers (two DDS hops and the simulator's executor included).

``--control-source policy`` runs the simulator on the planner's ``policy`` topic instead
(executed at every plant step, docs/policy.md); the summary then adds the plant-side
execution cost per step (``policy_step_us_*``, measured at the plant), the policy's age
when applied (``policy_age_ms_*``: the state's stamp minus the policy's start stamp) and
its latency (``policy_latency_ms_*``: received at the simulator minus its start stamp).
"""
from __future__ import annotations

import argparse
import json
import os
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
    parser.add_argument('--control-source', choices=names.CONTROL_SOURCES,
                        default=names.CONTROL_SOURCE_COMMAND,
                        help="what drives the plant: the planner's commands (default) or its "
                        'policy, executed by the simulator at every step')
    parser.add_argument('--param', action='append', default=[], metavar='NODE:NAME:=VALUE',
                        help='extra parameter, e.g. planner_node:iterations_per_replan:=5')
    parser.add_argument('--runs', type=int, default=1,
                        help='run N times (bags numbered -run1, -run2, ...) and report the '
                        'median of each figure, the load average and every run')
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


def summarise(task: str, duration: float, bag: Path) -> dict[str, object]:
    """The demo's summary from the recorded bag (:mod:`i2c_ros.bag.analyze`).

    ``upright`` and ``time_to_upright_s`` only for tasks with an upright angle.
    """
    from i2c_ros import tasks
    from i2c_ros.bag.analyze import analyze_bag, wrap_angle

    analysis = analyze_bag(bag, task_name=task if task in tasks.BUILTIN else None)
    s, series = analysis.summary, analysis.series
    upright: bool | None = None
    if series.states.size and series.angle_index is not None:
        t = series.state_t
        last = t >= t[-1] - 1.0
        theta = np.array([wrap_angle(v) for v in series.states[last, series.angle_index]])
        upright = bool(t[-1] - t[0] >= 1.0 and np.all(np.abs(theta) < 0.2))
    policy = _policy_figures(s)
    replan_hz = s.get('replan_hz')
    topics = {k.lstrip('/'): v for k, v in s.get('topics', {}).items()}
    planner = s.get('planner_status') or {}
    simulator = s.get('simulator_status') or {}
    swing_up: dict[str, object] = {} if upright is None else {
        'upright': upright, 'time_to_upright_s': s.get('time_to_upright_s')}
    final = series.states[-1].tolist() if series.states.size else None
    return {
        'task': task, 'control_source': policy.pop('control_source'), 'duration_s': duration,
        **swing_up, 'final_state': final,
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
        + int(simulator.get(names.REJECTED_COMMANDS, 0) or 0)
        + int(simulator.get(names.REJECTED_POLICIES, 0) or 0),
        'overruns': s.get('overruns'), **policy, 'bag': str(bag),
    }


def _policy_figures(s: dict[str, Any]) -> dict[str, Any]:
    """``control_source`` and, in policy mode, the policy path's figures (module docstring)."""
    simulator = s.get('simulator_status') or {}
    recorded = s.get('simulator_parameters') or {}
    source = str(simulator.get(names.CONTROL_SOURCE)
                 or recorded.get(names.CONTROL_SOURCE) or names.CONTROL_SOURCE_COMMAND)
    if source != names.CONTROL_SOURCE_POLICY:
        return {'control_source': source}
    status = {'policy_step_us_p50': names.POLICY_STEP_US,
              'policy_step_us_p99': names.POLICY_STEP_US_P99,
              'policy_step_cpu_us_p50': names.POLICY_STEP_CPU_US,
              'policy_age_ms_p50': names.POLICY_AGE_MS_P50,
              'policy_age_ms_p99': names.POLICY_AGE_MS_P99,
              'policy_gate_inside': names.POLICY_GATE_INSIDE}
    return {'control_source': source,
            **{key: _number(simulator.get(name)) for key, name in status.items()},
            'policy_latency_ms_p50': s.get('policy_latency_ms_p50'),
            'policy_latency_ms_p99': s.get('policy_latency_ms_p99'),
            'policies': s.get('policy_count'), 'applied_inputs': s.get('applied_input_count'),
            names.POLICY_STALE_STEPS: int(simulator.get(names.POLICY_STALE_STEPS, 0) or 0)}


def run(args: argparse.Namespace) -> int:
    """Run the demo (``--runs`` times) and print the summary (the median of the runs)."""
    if args.duration <= 0:
        raise ValueError('--duration must be positive')
    if args.runs < 1:
        raise ValueError('--runs must be at least 1')
    from i2c_ros import tasks

    task = tasks.make(args.task, args.task_args or None)
    config = Path(args.config) if args.config else (
        config_path(args.task) if args.task in tasks.BUILTIN else None)
    if config is not None and not config.is_file():
        raise CommandError(f'no parameter file {config}')
    stamp = datetime.now(timezone.utc).strftime('%Y%m%dT%H%M%SZ')
    first = Path(args.bag or f'bags/{task.name}-{stamp}.mcap').resolve()
    bags = [first] if args.runs == 1 else [
        first.with_name(f'{first.stem}-run{i + 1}{first.suffix}') for i in range(args.runs)]
    for bag in bags:
        if bag.exists():
            raise CommandError(f'{bag} exists; choose another --bag')
    first.parent.mkdir(parents=True, exist_ok=True)
    results, load, ok = [], [os.getloadavg()[0]], True
    for bag in bags:
        result = _run_once(args, bag, config)
        results.append(result)
        load.append(os.getloadavg()[0])
        ok = ok and all(c == 0 for c in result['exit_codes'].values())
    result = results[0] if args.runs == 1 else median_of_runs(results, load)
    if args.json:
        print(json.dumps(result))
    else:
        print(format_summary(result))
    return 0 if ok else 1


def _run_once(args: argparse.Namespace, bag: Path, config: Path | None) -> dict[str, Any]:
    log_dir = Path(tempfile.mkdtemp(prefix='i2c-ros-demo-'))
    with DomainLock(args.domain_id) as domain:
        if not args.json:
            print(f'demo: {args.task} for {args.duration:.0f} s on ROS_DOMAIN_ID '
                  f'{domain.domain_id}; starting the planner (compiles and solves cold, '
                  f'logs in {log_dir}) ...', file=sys.stderr)
        params = [f'{names.SIMULATOR_NODE}:{names.CONTROL_SOURCE}:={args.control_source}',
                  *args.param]
        codes = run_closed_loop(args.task, args.duration, bag, domain.domain_id, params,
                                log_dir, config, args.task_args)
    result = summarise(args.task, args.duration, bag)
    result['exit_codes'] = codes
    if all(c == 0 for c in codes.values()):
        shutil.rmtree(log_dir, ignore_errors=True)
    return result


def median_of_runs(results: list[dict[str, Any]], load: list[float]) -> dict[str, Any]:
    """One summary of several runs: the median of each number over the runs that have it.

    A flag (``upright``) becomes the number of runs where it holds, text and lists are the
    first run's; ``per_run`` keeps every run's summary and ``load_average_1min`` the load
    before the first run and after each.
    """
    out: dict[str, Any] = {'runs': len(results)}
    for key, value in results[0].items():
        values = [r.get(key) for r in results]
        if isinstance(value, bool):
            out[key] = sum(bool(v) for v in values)
        elif isinstance(value, (int, float)) or value is None:
            numbers = [float(v) for v in values if isinstance(v, (int, float))
                       and not isinstance(v, bool)]
            out[key] = float(np.median(numbers)) if numbers else None
        elif key not in ('bag', 'exit_codes', 'final_state'):
            out[key] = value
    out['load_average_1min'] = [round(v, 2) for v in load]
    out['per_run'] = results
    return out


UNITS = {'duration_s': ('s', 1), 'time_to_upright_s': ('s', 2), 'cost': ('', 1),
         'replan_hz': ('Hz', 1), 'solve_ms_p50': ('ms', 2), 'solve_ms_p99': ('ms', 2),
         'command_latency_ms_p50': ('ms', 2), 'command_latency_ms_p99': ('ms', 2),
         'round_trip_ms_p50': ('ms', 2), 'round_trip_ms_p99': ('ms', 2),
         'policy_step_us_p50': ('us', 1), 'policy_step_us_p99': ('us', 1),
         'policy_step_cpu_us_p50': ('us', 1),
         'policy_age_ms_p50': ('ms', 1), 'policy_age_ms_p99': ('ms', 1),
         'policy_latency_ms_p50': ('ms', 2), 'policy_latency_ms_p99': ('ms', 2)}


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
