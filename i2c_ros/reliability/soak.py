"""The soak: a long closed loop (cartpole at 250 Hz, recording) measured over time.

Figures: resident memory (``VmRSS``) of each node at the start and the end and its slope
in MB/h (least squares over the samples after the first ``warm_s`` seconds); per minute of
the run the p99 of the round trip (a command's log time at the simulator minus the stamp
of the state it answers, from the bag) and the planner's own ``command_latency_ms_p99``
(state received to command published, its last 2000 commands, from the last planner
status of the minute); the planner's overruns, solver failures, timeouts and rejected
states and the simulator's rejected commands; and the bag's message counts against what
the nodes say they published (``published_commands`` and ``replans`` of the planner's last
status, ``state_published`` of the simulator's summary): nothing lost on a clean stop.
The simulator records one plan in ``record_plans_every`` (the count expected is the
replans divided by it, rounded up) and every command (its recorder's own reliable reader);
the plant's best-effort, keep-last-1 ``command`` reader drops a command that a newer one
overtakes in the queue, counted in ``commands_overtaken`` (published minus received).

The clean stop is the planner first (SIGINT: it sends its safe output and a last status,
which the running simulator records), then the simulator (SIGINT: it drains and
finalises the bag).
"""
from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from i2c_ros.analysis.scan import Scan, scan
from i2c_ros.evaluation.machine import load_text
from i2c_ros.reliability.bagscan import as_dict
from i2c_ros.reliability.loop import Loop, Progress, rss_mb, tracebacks
from i2c_ros.wire import names

SAMPLE_S = 5.0
PLANNER_COUNTERS = ('replans', 'overruns', 'solver_failures', 'timeouts', 'rejected_states',
                    'non_finite_commands', 'commands', 'published_commands')


def slope_mb_per_h(samples: list[tuple[float, float]], warm_s: float) -> float | None:
    """Least-squares slope of ``(t s, MiB)`` samples after ``warm_s``, in MiB per hour."""
    kept = [(t, v) for t, v in samples if t >= warm_s]
    if len(kept) < 3:
        return None
    t, v = np.array(kept).T
    return float(np.polyfit(t, v, 1)[0] * 3600.0)


def per_minute(s: Scan) -> list[dict[str, Any]]:
    """Per whole minute of log time: commands, round trip p99 and the planner's own p99."""
    stamped_log = s.command_log[s.command_stamp > 0]
    if not s.state_log.size or not stamped_log.size:
        return []
    start = int(s.state_log[0])
    trip = s.round_trip_ms()
    minute = (stamped_log - start) // 60_000_000_000
    rows = []
    for m in range(int(minute.max()) + 1):
        sel = minute == m
        end_ns = start + (m + 1) * 60_000_000_000
        own = s.last_status(names.PLANNER_STATUS, end_ns).get(names.COMMAND_LATENCY_MS_P99)
        rows.append({'minute': m + 1, 'commands': int(sel.sum()),
                     'round_trip_ms_p99': float(np.percentile(trip[sel], 99)) if sel.any()
                     else None,
                     'planner_latency_ms_p99': float(own) if own not in (None, 'nan') else None})
    return rows


def run_soak(duration_s: float, work_dir: Path, domain_id: int, task: str = 'cartpole',
             quiet: bool = False) -> dict[str, Any]:
    """Run the soak for ``duration_s`` seconds of closed loop; return its figures."""
    say = Progress('soak', quiet)
    loop = Loop(task, domain_id, work_dir / 'logs')
    bag = work_dir / f'soak-{task}.mcap'
    samples: dict[str, list[tuple[float, float]]] = {'planner': [], 'simulator': []}
    loads: list[str] = [load_text()]
    codes: dict[str, int | None] = {}
    try:
        say(f'starting {task} (the planner compiles and solves cold); load {loads[0]}')
        planner = loop.start_planner()
        sim = loop.start_simulator(bag)
        start = time.monotonic()
        say(f'closed loop running for {duration_s:.0f} s; bag {bag}')
        next_sample, next_report = start, start + min(60.0, duration_s / 4)
        while (now := time.monotonic()) < start + duration_s:
            loop.check_alive(planner, sim)
            if now >= next_sample:
                for name, proc in (('planner', planner), ('simulator', sim)):
                    value = rss_mb(proc.pid)
                    if value is not None:
                        samples[name].append((now - start, value))
                next_sample += min(SAMPLE_S, duration_s / 10)
            if now >= next_report:
                loads.append(load_text())
                say(f'{now - start:.0f}/{duration_s:.0f} s: RSS planner '
                    f"{samples['planner'][-1][1]:.0f} MiB, simulator "
                    f"{samples['simulator'][-1][1]:.0f} MiB; load {loads[-1]}")
                next_report += min(60.0, duration_s / 4)
            time.sleep(0.2)
        loads.append(load_text())
        say('stopping: the planner first, then the simulator')
        codes['planner'] = loop.stop(planner)
        time.sleep(0.5)
        codes['simulator'] = loop.stop(sim)
    finally:
        codes = {**loop.close(), **codes}
    say('reading the bag back')
    return soak_figures(scan(bag, task), samples, duration_s, task, loads, codes,
                        tracebacks(loop.logs()))


def soak_figures(s: Scan, samples: dict[str, list[tuple[float, float]]], duration_s: float,
                 task: str, loads: list[str], codes: dict[str, int | None],
                 traces: int) -> dict[str, Any]:
    """The soak's figures from its bag, memory samples and exit codes (module docstring)."""
    warm = min(60.0, duration_s / 4)
    memory = {name: {'start_mib': v[0][1] if v else None, 'end_mib': v[-1][1] if v else None,
                     'slope_mib_per_h': slope_mb_per_h(v, warm), 'samples': len(v)}
              for name, v in samples.items()}
    planner = as_dict(s.last_status(names.PLANNER_STATUS), *PLANNER_COUNTERS)
    summary = s.summary()
    trip = s.round_trip_ms()
    published = {'state': summary.get('state_published'),
                 'command': planner.get('published_commands'),
                 'command_covariance': planner.get('published_commands'),
                 'plan': planner.get('replans')}
    expected = expected_counts(published, summary, plans_every(s))
    recorded = {k: s.counts.get(k, 0) for k in published}
    return {
        'task': task, 'duration_s': duration_s, 'load_average': loads,
        'memory': memory, 'per_minute': per_minute(s),
        'round_trip_ms_p50': float(np.percentile(trip, 50)) if trip.size else None,
        'round_trip_ms_p99': float(np.percentile(trip, 99)) if trip.size else None,
        'round_trip_ms_max': float(trip.max()) if trip.size else None,
        'states_answered': float(np.isin(s.state_stamp, s.command_stamp).mean())
        if s.state_stamp.size else None,
        'planner': planner,
        'simulator': {k: summary.get(k) for k in (
            'steps', 'state_published', names.REJECTED_COMMANDS, 'untrusted_command_stamps',
            'catch_up_steps', 'command_timeouts', 'nonfinite_steps')},
        'published': published, 'expected': expected, 'recorded': recorded,
        'commands_overtaken': _difference(published['command'], received_commands(summary)),
        'counts_equal': expected == recorded,
        'non_finite_commands_in_bag': s.non_finite_commands(),
        'bag_truncated': s.truncated, 'exit_codes': codes, 'tracebacks': traces,
        'ok': (all(c == 0 for c in codes.values()) and traces == 0 and not s.truncated
               and expected == recorded
               and not math.isnan(float(planner.get('replans') or math.nan))),
    }


def plans_every(s: Scan) -> int:
    """The simulator's ``record_plans_every`` from the bag's parameter record (1 without)."""
    record = s.metadata.get(names.SIMULATOR_PARAMETERS, {})
    try:
        return max(1, int(json.loads(record.get(names.RECORD_PLANS_EVERY, '1'))))
    except (TypeError, ValueError):
        return 1


def expected_counts(published: dict[str, Any], summary: dict[str, Any], every: int
                    ) -> dict[str, Any]:
    """What a complete bag holds (``None`` where a count is unknown).

    Every state, command and covariance published, one plan in ``every`` of the replans.
    """
    plans = published['plan']
    return {**published, 'plan': None if plans is None else math.ceil(int(plans) / every)}


def received_commands(summary: dict[str, Any]) -> int | None:
    """The commands the plant's reader took (accepted or rejected; ``None``: unknown)."""
    accepted = summary.get(names.ACCEPTED_COMMANDS)
    rejected = summary.get(names.REJECTED_COMMANDS)
    return None if accepted is None or rejected is None else int(accepted) + int(rejected)


def _difference(a: Any, b: Any) -> int | None:
    return None if a is None or b is None else int(a) - int(b)


__all__ = ['expected_counts', 'plans_every', 'received_commands', 'run_soak', 'slope_mb_per_h',
           'soak_figures']
