"""Fuzzed inputs: states and parameter sets into a closed loop, MCAP files into commands.

Live part (one pendulum closed loop, recording): after ``settle_s`` the fuzzer
(:mod:`i2c_ros.ros.fuzz_publisher`) publishes ``states`` generated states on ``state`` next
to the simulator's, then sends ``param_sets`` random parameter sets to both nodes and sets
the changed parameters back. Counted from the bag and the logs: non-finite commands,
tracebacks, whether the nodes are alive and stop cleanly (a hang would not), the states
the planner refused, and how long control was lost: the longest time without a command
answering one of the simulator's own states, in each phase (during the parameter phase
this includes what valid random values do, e.g. a horizon change restarts the plan cold);
and the time to upright after the parameters are restored. The fuzz states the planner
took (valid by chance: the right names and lengths, finite values, a stamp it trusts)
are its accepted states in the window less the simulator's states in it; the rest were
refused or dropped by the best-effort subscription's queue.

Files part: ``mutants`` mutated copies (:mod:`~i2c_ros.reliability.mutate`) of the run's
own bag through ``analyze --json`` (every tenth also without ``--json``, the text
summary) and the first ``replays`` of them through ``replay --rate 50 --wait 0``, in a
worker process (:mod:`~i2c_ros.reliability.cli_worker`) on the same private domain:
exit codes, tracebacks, hangs (over ``JOB_TIMEOUT_S``), ``NaN``/``Infinity`` in the
output, and crashes of the worker.
"""
from __future__ import annotations

import json
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path
from typing import Any

from i2c_ros.analysis.scan import Scan, scan
from i2c_ros.evaluation.machine import load_text
from i2c_ros.reliability.bagscan import answered_gap_s, counter_change, upright_from
from i2c_ros.reliability.loop import Loop, Progress, tracebacks
from i2c_ros.reliability.mutate import mutants

JOB_TIMEOUT_S = 60.0


def fuzzer(loop: Loop, args: list[str], timeout: float) -> dict[str, Any]:
    """Run the fuzzing publisher with the loop's environment; its last JSON line."""
    cmd = [sys.executable, '-m', 'i2c_ros.ros.fuzz_publisher', *args]
    try:
        done = subprocess.run(cmd, env=loop.children.env, capture_output=True, text=True,
                              timeout=timeout)
    except subprocess.TimeoutExpired:
        return {'error': f'fuzzer did not finish in {timeout:.0f} s'}
    lines = [ln for ln in done.stdout.splitlines() if ln.startswith('{')]
    if done.returncode != 0 or not lines:
        return {'error': f'fuzzer exit {done.returncode}: {done.stderr.strip()[-300:]}'}
    result: dict[str, Any] = json.loads(lines[-1])
    return result


def _state_figures(s: Scan, start_ns: int, end_ns: int) -> dict[str, Any]:
    """What the planner made of the fuzz states sent between ``start_ns`` and ``end_ns``."""
    until = end_ns + 10**9

    def delta(key: str) -> int:
        return counter_change(s, key, start_ns, until)

    own = int(((s.state_log >= start_ns) & (s.state_log < until)).sum())
    return {'refused_by_planner': delta('rejected_states'),
            'taken_by_planner': max(0, delta('states') - own),
            'control_lost_s': answered_gap_s(s, start_ns, until)}


def run_live(work_dir: Path, domain_id: int, task: str, states: int, rate: float,
             param_sets: int, settle_s: float, seed: int, say: Progress
             ) -> tuple[dict[str, Any], Path]:
    """The live part (module docstring); returns its figures and the bag."""
    loop = Loop(task, domain_id, work_dir / 'logs')
    bag = work_dir / f'fuzz-{task}.mcap'
    marks: dict[str, int] = {}
    try:
        planner = loop.start_planner()
        sim = loop.start_simulator(bag)
        time.sleep(settle_s)
        say(f'{states} generated states at {rate:g} Hz')
        marks['states'] = time.time_ns()
        sent = fuzzer(loop, ['states', str(states), str(seed), str(rate)],
                       states / rate + 60.0)
        marks['states_end'] = time.time_ns()
        time.sleep(2.0)
        loop.check_alive(planner, sim)
        say(f'{param_sets} random parameter sets to both nodes, then restored')
        marks['params'] = time.time_ns()
        params = fuzzer(loop, ['params', str(param_sets), str(seed)], param_sets * 5.0 + 60.0)
        marks['restored'] = time.time_ns()
        time.sleep(settle_s)
        alive = planner.poll() is None and sim.poll() is None
    finally:
        codes = loop.close()
    s = scan(bag, task)
    end = int(s.state_log[-1]) if s.state_log.size else marks['restored']
    return {
        'states': {**sent, **_state_figures(s, marks['states'], marks['states_end'])},
        'params': {**params, 'control_lost_s': answered_gap_s(s, marks['params'],
                                                              marks['restored']),
                   'upright_after_restore_s': upright_from(s, marks['restored']),
                   'control_lost_after_restore_s': answered_gap_s(s, marks['restored'], end)},
        'non_finite_commands': s.non_finite_commands(),
        'nodes_alive_at_the_end': alive, 'exit_codes': codes,
        'tracebacks': tracebacks(loop.logs()),
    }, bag


def run_files(work_dir: Path, bag: Path, env: dict[str, str], count: int, replays: int,
              seed: int, say: Progress) -> dict[str, Any]:
    """The files part (module docstring): mutants of ``bag`` through analyze and replay."""
    folder = work_dir / 'mutants'
    folder.mkdir(parents=True, exist_ok=True)
    jobs: list[dict[str, Any]] = []
    kinds: list[str] = []
    for i, (kind, data) in enumerate(mutants(bag.read_bytes(), count, seed)):
        path = folder / f'{i:05d}-{kind}.mcap'
        path.write_bytes(data)
        kinds.append(kind)
        jobs.append({'argv': ['analyze', str(path), '--json'], 'timeout': JOB_TIMEOUT_S,
                     'command': 'analyze --json', 'kind': kind})
        if i % 10 == 0:
            jobs.append({'argv': ['analyze', str(path)], 'timeout': JOB_TIMEOUT_S,
                         'command': 'analyze', 'kind': kind})
        if i < replays:
            jobs.append({'argv': ['replay', str(path), '--rate', '50', '--wait', '0'],
                         'timeout': JOB_TIMEOUT_S, 'command': 'replay', 'kind': kind})
    jobs_file = work_dir / 'mutant-jobs.json'
    jobs_file.write_text(json.dumps(jobs))
    say(f'{count} mutated bags ({dict(Counter(kinds))}): {len(jobs)} command runs')
    results: dict[int, dict[str, Any]] = {}
    worker_crashes, first = 0, 0
    while first < len(jobs):
        cmd = [sys.executable, '-m', 'i2c_ros.reliability.cli_worker', str(jobs_file),
               str(first)]
        with subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.DEVNULL, text=True) as worker:
            assert worker.stdout is not None
            for line in worker.stdout:
                if line.startswith('{'):
                    outcome = json.loads(line)
                    results[outcome['index']] = outcome
                    if len(results) % 200 == 0:
                        say(f'{len(results)}/{len(jobs)} command runs done')
        done = max(results, default=first - 1) + 1
        if done < len(jobs):  # the worker died on job ``done``
            worker_crashes += 1
            results[done] = {'index': done, 'code': None, 'crash': True}
            done += 1
        first = done
    by_command: dict[str, dict[str, Any]] = {}
    for index, job in enumerate(jobs):
        r = results.get(index, {})
        row = by_command.setdefault(job['command'], {
            'runs': 0, 'exit_codes': Counter(), 'tracebacks': 0, 'hangs': 0,
            'non_finite_outputs': 0, 'crashes': 0, 'examples': []})
        row['runs'] += 1
        row['exit_codes'][str(r.get('code'))] += 1
        row['tracebacks'] += int(bool(r.get('traceback')))
        row['hangs'] += int(bool(r.get('hang')))
        row['non_finite_outputs'] += int(bool(r.get('non_finite')))
        row['crashes'] += int(bool(r.get('crash')))
        if (r.get('traceback') or r.get('hang') or r.get('crash')) and len(row['examples']) < 5:
            row['examples'].append({'kind': job['kind'], 'argv': job['argv'][:2],
                                    'exception': r.get('exception', '')})
    for row in by_command.values():
        row['exit_codes'] = dict(row['exit_codes'])
    return {'mutants': count, 'kinds': dict(Counter(kinds)), 'runs': len(jobs),
            'by_command': by_command, 'worker_crashes': worker_crashes}


def run_fuzz(work_dir: Path, domain_id: int, task: str = 'pendulum', states: int = 5000,
             rate: float = 500.0, param_sets: int = 300, mutant_count: int = 1000,
             replays: int = 100, settle_s: float = 8.0, seed: int = 0,
             quiet: bool = False) -> dict[str, Any]:
    """Both parts (module docstring); returns the figures."""
    say = Progress('fuzz', quiet)
    load = [load_text()]
    say(f'live part: {task} closed loop; load {load[0]}')
    live, bag = run_live(work_dir, domain_id, task, states, rate, param_sets, settle_s, seed,
                         say)
    loop_env = Loop(task, domain_id, work_dir / 'logs').children.env
    files = run_files(work_dir, bag, loop_env, mutant_count, replays, seed, say)
    load.append(load_text())
    return {'task': task, 'seed': seed, 'load_average': load, 'live': live, 'files': files}


__all__ = ['fuzzer', 'run_files', 'run_fuzz', 'run_live']
