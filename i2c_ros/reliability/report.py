"""``docs/results/reliability.md`` from the parts' JSON files, and each part's checks.

Each part's figures are kept as ``<results>/reliability/<part>.json`` (with ``meta``: the
command, the machine, the start and end time), so the parts can be run separately; the
Markdown file is rebuilt from every JSON file present. :func:`checks` gives the pass/fail
lines of one part (what it must show); the command exits non-zero when one fails.
"""
from __future__ import annotations

import json
import math
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any

from i2c_ros.evaluation.machine import commit, cpu_model

PARTS = ('soak', 'faults', 'twohosts', 'fuzz', 'goals')


def machine() -> str:
    """The CPU model, the number of CPUs and the Python version."""
    return f'{os.cpu_count()} vCPU {cpu_model()}, Python ' \
        f'{platform.python_version()}, {platform.system()} {platform.release()}'


def meta(started: float) -> dict[str, str]:
    """The ``meta`` record of a part run from ``started`` (``time.time()``) until now."""
    fmt = '%Y-%m-%d %H:%M:%S UTC'
    return {'command': 'i2c-ros ' + ' '.join(sys.argv[1:]) if sys.argv[0].endswith(
        ('i2c-ros', 'cli.py')) else ' '.join(sys.argv), 'machine': machine(),
        'started': time.strftime(fmt, time.gmtime(started)),
        'finished': time.strftime(fmt, time.gmtime()), 'commit': str(commit() or 'unknown')}


def _f(value: Any, digits: int = 2) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return 'n/a'
    if isinstance(value, bool):
        return 'yes' if value else 'no'
    if isinstance(value, float):
        return 'inf' if math.isinf(value) else f'{value:.{digits}f}'
    return str(value)


def checks(part: str, r: dict[str, Any]) -> list[tuple[str, bool]]:
    """The pass/fail lines of one part's figures (module docstring)."""
    if part == 'soak':
        return [('bag holds what was published (plans: one in record_plans_every)',
                 bool(r['counts_equal'])),
                ('clean exits, no traceback', all(c == 0 for c in r['exit_codes'].values())
                 and r['tracebacks'] == 0),
                ('no non-finite command', r['non_finite_commands_in_bag'] == 0)]
    if part == 'faults':
        st, pk, sk = r['stall'], r['planner_kill'], r['simulator_kill']
        return [('stall: every stale command refused',
                 st['stale_commands_refused'] >= st['stale_commands_arrived']),
                ('stall: zero input from command_timeout until control is back',
                 bool(st['zero_within_command_timeout'] and st['zero_input_while_stalled'])),
                ('stall: upright again', st['resume_to_upright_for_good_s'] is not None),
                ('planner kill: zero effort within command_timeout',
                 bool(pk['zero_within_command_timeout'])),
                ('planner kill: zero held until the new planner',
                 bool(pk['zero_held_until_new_planner'])),
                ('planner kill: upright again', pk['kill_to_upright_for_good_s'] is not None),
                ('simulator kill: bag read back to its last chunk',
                 sk['bag_truncated'] and sk['bag_read_to_s_before_kill'] < 1.0),
                ('simulator kill: planner timeout output before the new plant',
                 bool(sk['planner_timeout_before_the_new_plant'])),
                ('simulator kill: cold plan on a state of the new plant',
                 bool(sk['first_replan_cold'] and sk['first_replan_on_a_new_state'])),
                ('simulator kill: no command from the old plan',
                 (sk['new_states_left_unanswered'] or 0) >= 1),
                ('no traceback', r['tracebacks'] == 0)]
    if part == 'twohosts':
        return [(f"{run['condition']}: no crash", not run['crash']) for run in r['runs']] + [
            ('namespaces removed', not r.get('namespaces_left'))]
    if part == 'goals':
        return _goal_checks(r)
    live, files = r['live'], r['files']
    rows = [('live: no non-finite command', live['non_finite_commands'] == 0),
            ('live: nodes alive, clean exits', bool(live['nodes_alive_at_the_end']) and all(
                c == 0 for c in live['exit_codes'].values())),
            ('live: no traceback', live['tracebacks'] == 0),
            ('live: no parameter call unanswered', live['params'].get('timeouts', 1) == 0)]
    for name, row in files['by_command'].items():
        rows.append((f'{name}: no crash, traceback, hang or non-finite output',
                     row['tracebacks'] + row['hangs'] + row['crashes']
                     + row['non_finite_outputs'] == 0))
    return rows


def _goal_checks(r: dict[str, Any]) -> list[tuple[str, bool]]:
    good, bad = r['good_goal'], r['bad_goals']
    return [('no non-finite command', r['non_finite_commands'] == 0),
            ('nodes alive, clean exits', bool(r['nodes_alive_at_the_end']) and all(
                c == 0 for c in r['exit_codes'].values())),
            ('no traceback', r['tracebacks'] == 0),
            ('every bad goal sent', bad.get('sent') is not None and 'error' not in bad),
            ('no bad goal taken', r['taken_by_planner'] == 0),
            ('most bad goals reached the planner and were refused',
             r['refused_by_planner'] >= 0.5 * bad.get('sent', 0) > 0),
            ('good goal reached before the fuzz', good['time_to_reach_s'] is not None),
            ('good goal held within tolerance through the fuzz',
             good['max_error_during_fuzz_m'] is not None
             and good['max_error_during_fuzz_m'] <= good['tolerance_m']),
            ('good goal reached at the end', bool(good['reached_at_end']))]


def _soak(r: dict[str, Any]) -> list[str]:
    m = r['memory']
    lines = [f"{r['task']}, {r['duration_s'] / 60:.1f} min of closed loop, recording.", '',
             '| node | RSS at start (MiB) | RSS at end (MiB) | slope after the first minute '
             '(MiB/h) | samples |', '|---|---|---|---|---|']
    lines += [f"| {name} | {_f(v['start_mib'], 1)} | {_f(v['end_mib'], 1)} | "
              f"{_f(v['slope_mib_per_h'], 2)} | {v['samples']} |" for name, v in m.items()]
    lines += ['', 'Per minute: commands, the round trip p99 (bag: command log time minus the '
              "stamp of the state it answers) and the planner's own latency p99 (state "
              'received to command published, its last 2000 commands, at the end of the '
              'minute; the load average when the harness printed its progress at about the '
              'end of the minute):', '', '| minute | commands | round trip p99 (ms) | '
              'planner p99 (ms) | load (1, 5, 15 min) |', '|---|---|---|---|---|']
    loads = r['load_average']
    whole = int(r['duration_s'] // 60)
    lines += [f"| {row['minute']}{'' if row['minute'] <= whole else ' (part)'} | "
              f"{row['commands']} | {_f(row['round_trip_ms_p99'])} | "
              f"{_f(row['planner_latency_ms_p99'])} | "
              f"{loads[row['minute']] if row['minute'] < len(loads) else ''} |"
              for row in r['per_minute']]
    p, s = r['planner'], r['simulator']
    lines += ['', f"Round trip over the run: p50 {_f(r['round_trip_ms_p50'])} ms, p99 "
              f"{_f(r['round_trip_ms_p99'])} ms, max {_f(r['round_trip_ms_max'])} ms; states "
              f"answered by a command: {_f(100 * (r.get('states_answered') or 0), 2)} %.", '',
              f"Planner: {p['replans']} replans, {p['overruns']} overruns (solve longer than "
              f"the replan period), {p['solver_failures']} solver failures, {p['timeouts']} "
              f"state timeouts, {p['rejected_states']} rejected states, "
              f"{p['non_finite_commands']} non-finite commands replaced by zero. Simulator: "
              f"{s['steps']} steps, {s['rejected_commands']} rejected commands, "
              f"{s['catch_up_steps']} catch-up steps, {s['command_timeouts']} command "
              'timeouts (one is expected at the end: the planner is stopped first).', '',
              '| topic | published (the nodes\' counters) | in the bag |', '|---|---|---|']
    lines += [f"| {k} | {_f(v)} | {r['recorded'][k]} |" for k, v in r['published'].items()]
    return lines


def _label(key: str) -> str:
    """``max_angle_rad_until_x`` -> ``max angle until x (rad)``; ``stall_s`` -> ``stall (s)``."""
    words = key.split('_')
    units = [w for w in words if w in ('s', 'rad', 'ms')]
    text = ' '.join(w for w in words if w not in units)
    return text + (f' ({units[0]})' if units else '')


def _table(rows: dict[str, Any]) -> list[str]:
    return ['| figure | value |', '|---|---|'] + [
        f'| {_label(k)} | {_f(v)} |' for k, v in rows.items()]


def _faults(r: dict[str, Any]) -> list[str]:
    lines = [f"{r['task']}, command_timeout {r['command_timeout_s']} s, one closed loop "
             'with the three faults in turn (times from the bags and logs).', '']
    for key, title in (('stall', 'Planner stalled with SIGSTOP, then SIGCONT'),
                       ('planner_kill', 'Planner killed with SIGKILL, a new one started'),
                       ('simulator_kill', 'Simulator killed with SIGKILL while recording, '
                        'a new one started')):
        lines += [f'**{title}**', '', *_table(r[key]), '']
        if key == 'stall' and r[key]['stale_commands_arrived'] == 0:
            lines += ['No stale command reached the simulator in this run (the stopped planner '
                      'sent nothing, and once resumed it answered fresh states); the refusal '
                      'itself is tested in test/ros/test_stamp_trust.py.', '']
    return lines


def _twohosts(r: dict[str, Any]) -> list[str]:
    lines = [f"{r['task']}, {r['duration_s']:.0f} s per condition; planner in one network "
             'namespace, simulator in the other, joined by a veth pair; discovery env '
             f"{r['discovery_env']}; {r.get('nft', '')}; {r.get('delay', '')}.", '']
    if r['skipped']:
        lines += ['Skipped: ' + '; '.join(r['skipped']), '']
    lines += ['| link | start to stepping (s) | upright at end | time to upright (s) | cost | '
              'command age p50 / p99 / max (ms) | states answered | control lost (s) | '
              'crash |', '|---|---|---|---|---|---|---|---|---|']
    for x in r['runs']:
        lines.append(
            f"| {x['condition']} | {_f(x['start_to_stepping_s'], 1)} | "
            f"{_f(x.get('upright_at_end'))} | {_f(x.get('time_to_upright_s'))} | "
            f"{_f(x.get('cost'), 0)} | {_f(x.get('command_age_ms_p50'), 1)} / "
            f"{_f(x.get('command_age_ms_p99'), 1)} / {_f(x.get('command_age_ms_max'), 1)} | "
            f"{_f(100 * x.get('states_answered', 0), 1)} % | {_f(x.get('control_lost_s'))} | "
            f"{_f(x['crash'])} |")
    return lines


def _fuzz(r: dict[str, Any]) -> list[str]:
    live, files = r['live'], r['files']
    lines = [f"{r['task']} closed loop, seed {r['seed']}.", '', '**Live**', '',
             *_table({'states sent': live['states'].get('sent'),
                      'refused by the planner': live['states'].get('refused_by_planner'),
                      'taken by the planner (valid by chance)':
                      live['states'].get('taken_by_planner'),
                      'control lost while states were fuzzed (s)':
                      live['states'].get('control_lost_s'),
                      'parameter sets': live['params'].get('sets'),
                      'parameters accepted / refused': f"{live['params'].get('accepted')} / "
                      f"{live['params'].get('refused')}",
                      'parameter calls unanswered': live['params'].get('timeouts'),
                      'control lost while parameters were fuzzed (s)':
                      live['params'].get('control_lost_s'),
                      'upright after the restore (s)':
                      live['params'].get('upright_after_restore_s'),
                      'non-finite commands': live['non_finite_commands'],
                      'tracebacks': live['tracebacks'],
                      'nodes alive at the end': live['nodes_alive_at_the_end'],
                      'exit codes': live['exit_codes']}),
             '', f"**Files**: {files['mutants']} mutated copies of the run's bag "
             f"({files['kinds']}), {files['runs']} command runs, worker crashes "
             f"{files['worker_crashes']}.", '',
             '| command | runs | exit codes | tracebacks | hangs | non-finite outputs | '
             'crashes |', '|---|---|---|---|---|---|---|']
    lines += [f"| `{k}` | {v['runs']} | {v['exit_codes']} | {v['tracebacks']} | {v['hangs']} | "
              f"{v['non_finite_outputs']} | {v['crashes']} |"
              for k, v in files['by_command'].items()]
    return lines


def _goals(r: dict[str, Any]) -> list[str]:
    bad, good = r['bad_goals'], r['good_goal']
    return [f"{r['task']} closed loop holding a good goal ({good['position']} m) while "
            f"{bad.get('sent')} bad goals arrive at {r['rate_hz']:g} Hz, seed {r['seed']}; "
            f"by kind: {bad.get('by_kind')}.", '',
            *_table({'refused by the planner': r['refused_by_planner'],
                     'taken by the planner': r['taken_by_planner'],
                     'dropped by the depth-1 goal queue': r['dropped_by_the_queue'],
                     'good goal: time to reach (s)': good['time_to_reach_s'],
                     'good goal: error before the fuzz (mm)': _mm(good['error_before_fuzz_m']),
                     'good goal: largest error during the fuzz (mm)':
                     _mm(good['max_error_during_fuzz_m']),
                     'good goal: error at the end (mm)': _mm(good['error_at_end_m']),
                     'largest command step during the fuzz (N m)':
                     r['max_command_step_during_fuzz_nm'],
                     'largest command step in the hold before it (N m)':
                     r['max_command_step_in_the_hold_before_nm'],
                     'control lost during the fuzz (s)': r['control_lost_during_fuzz_s'],
                     'solver failures': r['solver_failures'],
                     'non-finite commands': r['non_finite_commands'],
                     'tracebacks': r['tracebacks'],
                     'nodes alive at the end': r['nodes_alive_at_the_end'],
                     'exit codes': r['exit_codes']})]


def _mm(metres: float | None) -> float | None:
    return None if metres is None else 1e3 * metres


def _loads(loads: list[str]) -> str:
    """The load averages at the start and the end (and the highest 1-min one between)."""
    if len(loads) <= 2:
        return ' -> '.join(loads)
    peak = max(loads, key=lambda text: float(text.split(',')[0]))
    return f'{loads[0]} at the start, {loads[-1]} at the end, highest 1-min {peak}'


RENDER = {'soak': _soak, 'faults': _faults, 'twohosts': _twohosts, 'fuzz': _fuzz,
          'goals': _goals}
TITLES = {'soak': 'Soak', 'faults': 'Process faults', 'twohosts': 'Two hosts over a lossy link',
          'fuzz': 'Fuzzed inputs', 'goals': 'Bad goals into a running arm'}


def write(results_dir: Path) -> Path:
    """Rebuild ``<results_dir>/reliability.md`` from the JSON files; return its path."""
    lines = ['# Reliability figures', '',
             'Written by `i2c-ros reliability` (i2c_ros/reliability/, docs/reliability.md); '
             'each part lists its command, machine and load average. Every figure is '
             'measured by the harness from the nodes\' bags and logs.', '']
    for part in PARTS:
        path = results_dir / 'reliability' / f'{part}.json'
        if not path.exists():
            continue
        r = json.loads(path.read_text())
        info = r.get('meta', {})
        lines += [f'## {TITLES[part]}', '',
                  f"Command: `{info.get('command', '')}`; machine: {info.get('machine', '')}; "
                  f"{info.get('started', '')} to {info.get('finished', '')}"
                  f"{'; commit ' + info['commit'] if 'commit' in info else ''}; load average "
                  f"(1, 5, 15 min) {_loads(r.get('load_average', []))}.", '']
        lines += _section(part, r)
    out = results_dir / 'reliability.md'
    out.write_text('\n'.join(lines))
    return out


def _section(part: str, r: dict[str, Any]) -> list[str]:
    """The figures and checks of one part; a JSON file an older harness wrote, said so."""
    try:
        body = [*RENDER[part](r), '', 'Checks:', '']
        body += [f"- {'pass' if ok else 'FAIL'}: {text}" for text, ok in checks(part, r)]
    except (KeyError, TypeError) as error:
        return [f'These figures were written by an older version of the harness (no '
                f'{error}); run `i2c-ros reliability {part}` to measure them again.', '']
    return [*body, '']


__all__ = ['PARTS', 'checks', 'machine', 'meta', 'write']
