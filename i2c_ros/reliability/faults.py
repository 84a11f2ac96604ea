"""Process faults in one closed-loop run, read back from the bags and the logs.

The pendulum: it falls within a second or two without control and swings up again in a
few seconds. In order, ``settle_s`` apart (wall time; the bag's times are the same clock):

1. **stall**: the planner is stopped with SIGSTOP for ``stall_s`` and resumed (SIGCONT).
   Commands that reach the simulator older than its ``command_timeout`` (a command's age:
   its log time minus its stamp) must all be refused (``untrusted_command_stamps``), and
   the input is zero from ``command_timeout`` after the last command until control is back.
2. **planner killed**: SIGKILL; the simulator must hold zero effort from
   ``command_timeout`` after the last command (its status, every 0.1 s) until a restarted
   planner's first command; time to the first command and until upright again.
3. **simulator killed while recording**: SIGKILL; the bag must read back to its last chunk
   (the writer flushes every 0.5 s). The planner must go to its timeout output (its log);
   a restarted simulator (a second bag) must be answered, the planner's first replan on it
   must be cold, and no command may come from the plan of before the timeout.
"""
from __future__ import annotations

import math
import re
import signal
import time
from pathlib import Path
from typing import Any

import numpy as np

from i2c_ros import tasks
from i2c_ros.analysis.analyze import wrap_angle
from i2c_ros.analysis.recorded import simulator_parameters
from i2c_ros.evaluation.machine import load_text
from i2c_ros.reliability.bagscan import Scan, answered_gap_s, scan, upright_from
from i2c_ros.reliability.loop import Loop, Progress, tracebacks
from i2c_ros.wire import names

DIAGNOSTICS_PERIOD = 0.1
TIMEOUT_LINE = re.compile(r'\[(\d+\.\d+)\] \[[^\]]*planner_node\]: no state for')


def _statuses(s: Scan, name: str, start_ns: float, end_ns: float) -> list[dict[str, str]]:
    return [st.values for st in s.statuses
            if st.name.endswith(name) and start_ns <= st.t * 1e9 < end_ns]


def _first_status_time(s: Scan, name: str, key: str, value: str, start_ns: float) -> float:
    for st in s.statuses:
        if st.name.endswith(name) and st.t * 1e9 >= start_ns and st.values.get(key) == value:
            return st.t * 1e9
    return math.nan


def _zero_held(s: Scan, start_ns: float, end_ns: float) -> bool:
    held = _statuses(s, names.SIMULATOR_STATUS, start_ns, end_ns)
    return bool(held) and all(float(v.get('input', 'nan').split(',')[0]) == 0.0 for v in held)


def _max_angle(s: Scan, task: str, start_ns: float, end_ns: float) -> float | None:
    """The largest ``|theta|`` (upright coordinate, wrapped) logged in ``[start, end)``."""
    index = tasks.make(task).upright_index
    sel = (s.state_log >= start_ns) & (s.state_log < end_ns)
    if index is None or not sel.any():
        return None
    return float(max(abs(wrap_angle(v)) for v in s.states[sel, index]))


def _recovered(s: Scan, task: str, start_ns: float, control_ns: float) -> float | None:
    """Seconds from ``start_ns`` until upright for good, counted from ``control_ns`` on."""
    after = upright_from(s, task, int(control_ns)) if not math.isnan(control_ns) else None
    return None if after is None else (control_ns - start_ns) * 1e-9 + after


def _first_command_after(s: Scan, start_ns: float) -> float:
    later = s.command_log[s.command_log >= start_ns]
    return float(later[0]) if later.size else math.nan


def stall_figures(s: Scan, stop_ns: int, cont_ns: int, timeout_s: float,
                  task: str, end_ns: float) -> dict[str, Any]:
    """Figures of the SIGSTOP fault (module docstring, 1)."""
    window = (s.command_log >= stop_ns) & (s.command_log < end_ns) & (s.command_stamp > 0)
    age_s = (s.command_log[window] - s.command_stamp[window]) * 1e-9
    stale = int(np.sum(age_s > timeout_s))
    before = int(s.last_status(names.SIMULATOR_STATUS, stop_ns).get(
        'untrusted_command_stamps', 0))
    after = int(s.last_status(names.SIMULATOR_STATUS, end_ns).get('untrusted_command_stamps', 0))
    last_cmd = s.command_log[s.command_log < stop_ns]
    zero_from = (float(last_cmd[-1]) if last_cmd.size else stop_ns) + (timeout_s + 0.05) * 1e9
    back = _first_command_after(s, cont_ns)
    return {
        'stall_s': (cont_ns - stop_ns) * 1e-9,
        'stale_commands_arrived': stale, 'stale_commands_refused': after - before,
        'max_command_age_s': float(age_s.max()) if age_s.size else None,
        'zero_input_while_stalled': _zero_held(s, zero_from, min(back, cont_ns)),
        'first_command_after_resume_s': (back - cont_ns) * 1e-9,
        'control_lost_s': answered_gap_s(s, stop_ns - 10**9, end_ns),
        'max_angle_rad_until_control_is_back': _max_angle(s, task, stop_ns, back),
        'resume_to_upright_for_good_s': _recovered(s, task, cont_ns, back),
    }


def planner_kill_figures(s: Scan, kill_ns: int, restart_ns: int, timeout_s: float,
                         task: str, end_ns: float) -> dict[str, Any]:
    """Figures of the planner SIGKILL (module docstring, 2)."""
    last = s.command_log[s.command_log < kill_ns]
    last_ns = float(last[-1]) if last.size else math.nan
    zero_ns = _first_status_time(s, names.SIMULATOR_STATUS, 'timed_out', 'true', last_ns)
    first = _first_command_after(s, kill_ns)
    return {
        'zero_effort_after_last_command_s': (zero_ns - last_ns) * 1e-9,
        # seen through the statuses (one every DIAGNOSTICS_PERIOD, recorded as received,
        # on two cores shared with the restarting planner): up to two periods late
        'zero_within_command_timeout': bool((zero_ns - last_ns) * 1e-9
                                            <= timeout_s + 2 * DIAGNOSTICS_PERIOD + 0.05),
        'zero_held_until_new_planner': _zero_held(s, zero_ns, first),
        'restart_to_ready_s': (restart_ns - kill_ns) * 1e-9,
        'kill_to_first_command_s': (first - kill_ns) * 1e-9,
        'max_angle_rad_until_control_is_back': _max_angle(s, task, kill_ns, first),
        'kill_to_upright_for_good_s': _recovered(s, task, kill_ns, first),
        'control_lost_s': answered_gap_s(s, kill_ns, end_ns),
    }


def simulator_kill_figures(s1: Scan, s2: Scan, kill_ns: int, restart_ns: int,
                           planner_log: str, task: str) -> dict[str, Any]:
    """Figures of the simulator SIGKILL and restart (module docstring, 3)."""
    last_log = max(int(s1.state_log[-1]) if s1.state_log.size else 0,
                   int(s1.command_log[-1]) if s1.command_log.size else 0)
    timeouts = [float(m.group(1)) * 1e9 for m in TIMEOUT_LINE.finditer(planner_log)]
    timeout_ns = next((t for t in timeouts if t > kill_ns), math.nan)
    first_state = float(s2.state_log[0]) if s2.state_log.size else math.nan
    before = int(s1.last_status(names.PLANNER_STATUS).get('replans', 0))
    replans = [st for st in s2.statuses if st.name.endswith(names.PLANNER_STATUS)
               and int(st.values.get('replans', 0)) > before]
    # the start of the first replan after the restart: its status time minus its solve
    # time (the state path answers from the new plan as soon as it is installed, which can
    # be a few ms before the status is published)
    first_plan_ns = (float(replans[0].t * 1e9) - 1e6 * float(replans[0].values.get(
        'solve_ms', 0.0)) if replans else math.inf)
    answers = np.isin(s2.command_stamp, s2.state_stamp)  # not the timeout's zero output
    old_plan = int(np.sum(answers & (s2.command_log < first_plan_ns)))
    return {
        'bag_truncated': s1.truncated,
        'bag_messages_read': int(sum(s1.counts.values())),
        'bag_read_to_s_before_kill': (kill_ns - last_log) * 1e-9,
        'planner_timeout_output_after_s': (timeout_ns - kill_ns) * 1e-9,
        'first_answer_after_first_state_s': (
            float(s2.command_log[answers][0]) - first_state) * 1e-9 if answers.any() else None,
        # a state of the new plant: which of them reached the planner first depends on when
        # its subscription matched the new publisher, which the bag cannot see
        'first_replan_on_a_new_state': bool(s2.plan_stamp)
        and s2.plan_stamp[0] in set(int(v) for v in s2.state_stamp),
        'first_replan_cold': bool(replans and replans[0].values.get('cold_start') == 'true'),
        'commands_from_the_old_plan': old_plan,
        'restart_to_upright_s': _recovered(s2, task, restart_ns, first_state),
    }


def run_faults(work_dir: Path, domain_id: int, task: str = 'pendulum', settle_s: float = 10.0,
               stall_s: float = 2.0, quiet: bool = False) -> dict[str, Any]:
    """Run the three faults in one closed loop (module docstring); return the figures."""
    say = Progress('faults', quiet)
    loop = Loop(task, domain_id, work_dir / 'logs')
    bags = [work_dir / f'faults-{task}-1.mcap', work_dir / f'faults-{task}-2.mcap']
    sim_params = [f'diagnostics_period:={DIAGNOSTICS_PERIOD}']
    marks: dict[str, int] = {}
    load = [load_text()]
    try:
        say(f'starting {task}; load {load[0]}')
        planner = loop.start_planner()
        sim = loop.start_simulator(bags[0], sim_params)
        time.sleep(settle_s)
        say(f'fault 1: SIGSTOP the planner for {stall_s:g} s')
        marks['stop'] = time.time_ns()
        planner.send_signal(signal.SIGSTOP)
        time.sleep(stall_s)
        planner.send_signal(signal.SIGCONT)
        marks['cont'] = time.time_ns()
        time.sleep(settle_s)
        loop.check_alive(planner, sim)
        say('fault 2: SIGKILL the planner, then start a new one')
        marks['kill_planner'] = time.time_ns()
        planner.kill()
        planner.wait()
        time.sleep(1.0)
        planner = loop.start_planner()
        marks['planner_ready'] = time.time_ns()
        time.sleep(settle_s)
        loop.check_alive(planner, sim)
        say('fault 3: SIGKILL the simulator while recording, then start a new one')
        marks['kill_sim'] = time.time_ns()
        sim.kill()
        sim.wait()
        time.sleep(1.5)
        marks['restart_sim'] = time.time_ns()
        sim = loop.start_simulator(bags[1], sim_params)
        time.sleep(settle_s)
        loop.check_alive(planner, sim)
        load.append(load_text())
    finally:
        codes = loop.close()
    say('reading the bags back')
    s1, s2 = scan(bags[0], task), scan(bags[1], task)
    timeout = float(simulator_parameters(s1.metadata).get('command_timeout', 0.5))
    logs = loop.logs()
    planner_log = next((v for k, v in logs.items() if k == f'{names.PLANNER_NODE}-2'), '')
    return {
        'task': task, 'load_average': load, 'command_timeout_s': timeout,
        'stall': stall_figures(s1, marks['stop'], marks['cont'], timeout, task,
                               marks['kill_planner']),
        'planner_kill': planner_kill_figures(s1, marks['kill_planner'], marks['planner_ready'],
                                             timeout, task, marks['kill_sim']),
        'simulator_kill': simulator_kill_figures(s1, s2, marks['kill_sim'],
                                                 marks['restart_sim'], planner_log, task),
        'exit_codes_at_the_end': codes, 'tracebacks': tracebacks(logs),
    }


__all__ = ['planner_kill_figures', 'run_faults', 'simulator_kill_figures', 'stall_figures']
