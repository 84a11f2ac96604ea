"""Process faults in one closed-loop run, read back from the bags and the logs.

The pendulum: it falls within a second or two without control and swings up again in a
few seconds. In order, ``settle_s`` apart (wall time; the bag's times are the same clock):

1. **stall**: the planner is stopped with SIGSTOP for ``stall_s`` and resumed (SIGCONT).
   Commands that reach the simulator older than its ``command_timeout`` (a command's age:
   its log time minus its stamp) must all be refused (``untrusted_command_stamps``), and
   the input is zero from ``command_timeout`` after the last command until control is back.
2. **planner killed**: SIGKILL; the simulator must hold zero effort from
   ``command_timeout`` after the last command until a restarted planner's first command;
   time to the first command and until upright again.
3. **simulator killed while recording**: SIGKILL; the bag must read back to its last chunk
   (the writer flushes every 0.5 s). The planner must go to its timeout output (its log)
   before the new plant starts; a restarted simulator (a second bag) must be answered, the
   planner's first replan on it must be cold, and no command may come from the plan of
   before the timeout.

The checks read what the bags can prove, not when a process happened to be scheduled.
When the simulator zeroed its input comes from its own status (``timed_out``, and
``command_age``: its clock at the status minus its receive time of the last valid command),
bounded by :func:`zero_bound_s` from the configured timeout and periods. Which planner
sent a command comes from its stamp (the stamp of the state it answers): a state stamped
after a kill was never seen by the killed planner. Windows end at the log time of a
command, since a status logged before a command was sent before the simulator took it
(it takes a command in the callback that records it). Whether the old plan answered the
new plant comes from the planner's own counters (states taken minus states answered), not
from the plans in the bag: the new simulator's recorder may match the planner's plan
publisher after the cold plan went out, so the bag need not hold it.
"""
from __future__ import annotations

import math
import re
import signal
import time
from pathlib import Path
from typing import Any

import numpy as np

from i2c_ros.analysis.recorded import simulator_parameters
from i2c_ros.analysis.scan import Scan, scan
from i2c_ros.analysis.track import Status
from i2c_ros.evaluation.machine import load_text
from i2c_ros.reliability.bagscan import answered_gap_s, max_angle_from_upright, upright_from
from i2c_ros.reliability.loop import Loop, Progress, tracebacks
from i2c_ros.wire import names

DIAGNOSTICS_PERIOD = 0.1
TIMEOUT_LINE = re.compile(r'\[(\d+\.\d+)\] \[[^\]]*planner_node\]: no state for')


def zero_bound_s(timeout_s: float, step_s: float, period_s: float) -> float:
    """The largest ``command_age`` (s) at which the simulator may first report zero input.

    It zeroes the input at its first step after ``command_timeout`` and reports that in the
    same step (a new status level goes out at once), at the latest in its next status: one
    step period (``step_s``) and one status period (``period_s``) after the timeout. Twice
    both is allowed for a late step or status on a loaded machine; a timeout that comes at
    twice the configured one, or never, still fails.
    """
    return timeout_s + 2.0 * (step_s + period_s)


def _simulator_statuses(s: Scan, start_ns: float, end_ns: float) -> list[Status]:
    return [st for st in s.statuses
            if st.name.endswith(names.SIMULATOR_STATUS) and start_ns <= st.t * 1e9 < end_ns]


def _first_zeroed(s: Scan, after_ns: float) -> Status | None:
    """The first simulator status logged after ``after_ns`` reporting the command timed out."""
    if math.isnan(after_ns):
        return None
    return next((st for st in _simulator_statuses(s, after_ns, math.inf)
                 if st.values.get('timed_out') == 'true'), None)


def _command_age(st: Status | None) -> float | None:
    return None if st is None else float(st.values.get('command_age', 'nan'))


def _zero_held(s: Scan, start_ns: float, end_ns: float) -> bool:
    """Whether statuses were logged in ``[start, end)``, each timed out with zero input."""
    held = _simulator_statuses(s, start_ns, end_ns)
    return bool(held) and all(st.values.get('timed_out') == 'true' and float(
        st.values.get('input', 'nan').split(',')[0]) == 0.0 for st in held)


def _first_replan_status(s: Scan) -> Status | None:
    """The planner status of the first replan in ``s``, a bag begun while the planner timed out.

    From its state timeout until its next replan the planner's status is not OK; that
    replan sends an OK status at once (a new level), carrying its count of replans and its
    ``cold_start``. So the first OK status reports the first replan, and every status
    before it the count of the last replan before the timeout, one less. ``None`` when the
    bag cannot show which replan came first (no OK status, or counts that do not follow).
    """
    before: set[int] = set()
    for st in s.statuses:
        if not st.name.endswith(names.PLANNER_STATUS):
            continue
        count = int(st.values.get('replans', -1))
        if st.level != 0:
            before.add(count)
        else:
            return st if not before or before == {count - 1} else None
    return None


def _unanswered(st: Status | None) -> int | None:
    """The states the planner took but answered no command to, by its counters."""
    try:
        return None if st is None else int(st.values['states']) - int(st.values['commands'])
    except (KeyError, ValueError):
        return None


def _recovered(s: Scan, start_ns: float, control_ns: float) -> float | None:
    """Seconds from ``start_ns`` until upright for good, counted from ``control_ns`` on."""
    after = upright_from(s, int(control_ns)) if not math.isnan(control_ns) else None
    return None if after is None else (control_ns - start_ns) * 1e-9 + after


def _first_command_after(s: Scan, start_ns: float) -> float:
    later = s.command_log[s.command_log >= start_ns]
    return float(later[0]) if later.size else math.nan


def stall_figures(s: Scan, stop_ns: int, cont_ns: int, timeout_s: float,
                  end_ns: float, bound_s: float) -> dict[str, Any]:
    """Figures of the SIGSTOP fault (module docstring, 1); ``bound_s``: :func:`zero_bound_s`.

    Stale commands are counted up to the last simulator status before ``end_ns``, whose
    count of refused ones covers exactly those. The last command before the stall is the
    last one logged before the resume (those logged after the stop were in flight);
    control is back at the first command logged after the resume that is not older than
    ``command_timeout`` by the bag, the first the simulator may take (its own age of a
    command is the larger: it reads its clock after the recorder did).
    """
    # its counters include every command logged before it: the simulator records a command
    # and checks it in one callback, on one thread, and publishes its status from another
    counted = s.last(names.SIMULATOR_STATUS, end_ns)
    counted_ns = counted.t * 1e9 if counted is not None else -math.inf
    window = (s.command_log >= stop_ns) & (s.command_log < counted_ns) & (s.command_stamp > 0)
    age_s = (s.command_log[window] - s.command_stamp[window]) * 1e-9
    stale = int(np.sum(age_s > timeout_s))
    before = int(s.last_status(names.SIMULATOR_STATUS, stop_ns).get(
        'untrusted_command_stamps', 0))
    after = int(counted.values.get('untrusted_command_stamps', 0)) if counted else before
    last_cmd = s.command_log[s.command_log < cont_ns]
    last_ns = float(last_cmd[-1]) if last_cmd.size else math.nan
    zeroed = _first_zeroed(s, last_ns)
    zero_ns = zeroed.t * 1e9 if zeroed is not None else math.nan
    age = _command_age(zeroed)
    takeable = (s.command_log >= cont_ns) & (s.command_stamp > 0) & (
        s.command_log - s.command_stamp <= timeout_s * 1e9)
    back = float(s.command_log[takeable][0]) if takeable.any() else math.nan
    return {
        'stall_s': (cont_ns - stop_ns) * 1e-9,
        'stale_commands_arrived': stale, 'stale_commands_refused': after - before,
        'max_command_age_s': float(age_s.max()) if age_s.size else None,
        'zero_after_last_command_s': (zero_ns - last_ns) * 1e-9,
        'command_age_when_zeroed_s': age,
        'zero_within_command_timeout': age is not None and timeout_s < age <= bound_s,
        'zero_input_while_stalled': zero_ns < cont_ns and _zero_held(
            s, zero_ns, end_ns if math.isnan(back) else back),
        'first_command_after_resume_s': (_first_command_after(s, cont_ns) - cont_ns) * 1e-9,
        'first_takeable_command_after_resume_s': (back - cont_ns) * 1e-9,
        'control_lost_s': answered_gap_s(s, stop_ns - 10**9, end_ns),
        'max_angle_rad_until_control_is_back': max_angle_from_upright(s, stop_ns, back),
        'resume_to_upright_for_good_s': _recovered(s, cont_ns, back),
    }


def planner_kill_figures(s: Scan, kill_ns: int, restart_ns: int, timeout_s: float,
                         end_ns: float, bound_s: float) -> dict[str, Any]:
    """Figures of the planner SIGKILL (module docstring, 2); ``bound_s``: :func:`zero_bound_s`.

    The new planner's first command is the first one answering a state stamped after the
    kill (the killed planner never saw it); the old planner's last command is the last one
    stamped before the kill, in flight at the kill or not.
    """
    new = (s.command_log >= kill_ns) & (s.command_stamp > kill_ns)
    first = float(s.command_log[new][0]) if new.any() else math.nan
    old = s.command_log[(s.command_stamp <= kill_ns)
                        & (s.command_log < (end_ns if math.isnan(first) else first))]
    last_ns = float(old[-1]) if old.size else math.nan
    zeroed = _first_zeroed(s, last_ns)
    zero_ns = zeroed.t * 1e9 if zeroed is not None else math.nan
    age = _command_age(zeroed)
    return {
        'zero_effort_after_last_command_s': (zero_ns - last_ns) * 1e-9,
        'command_age_when_zeroed_s': age,
        'zero_within_command_timeout': age is not None and timeout_s < age <= bound_s,
        'zero_held_until_new_planner': zero_ns < first and _zero_held(s, zero_ns, first),
        'restart_to_ready_s': (restart_ns - kill_ns) * 1e-9,
        'kill_to_first_command_s': (first - kill_ns) * 1e-9,
        'max_angle_rad_until_control_is_back': max_angle_from_upright(s, kill_ns, first),
        'kill_to_upright_for_good_s': _recovered(s, kill_ns, first),
        'control_lost_s': answered_gap_s(s, kill_ns, end_ns),
    }


def simulator_kill_figures(s1: Scan, s2: Scan, kill_ns: int, restart_ns: int,
                           planner_log: str) -> dict[str, Any]:
    """Figures of the simulator SIGKILL and restart (module docstring, 3).

    From its timeout until its cold plan is in place the planner answers no state (it
    waits for the cold plan), and before and after it answers every state it takes; so the
    states it took but left unanswered grow across the restart by the states of the new
    plant that came before the cold plan: at least the one that plan was solved from.
    A planner that answered them from the plan of before the timeout leaves none.
    """
    last_log = max(int(s1.state_log[-1]) if s1.state_log.size else 0,
                   int(s1.command_log[-1]) if s1.command_log.size else 0)
    timeouts = [float(m.group(1)) * 1e9 for m in TIMEOUT_LINE.finditer(planner_log)]
    timeout_ns = next((t for t in timeouts if t > kill_ns), math.nan)
    first_state = float(s2.state_log[0]) if s2.state_log.size else math.nan
    source = s2.plan_stamp[0] if s2.plan_stamp else None
    answers = np.isin(s2.command_stamp, s2.state_stamp)  # not the timeout's zero output
    before = _unanswered(s1.last(names.PLANNER_STATUS))
    after = _unanswered(s2.last(names.PLANNER_STATUS))
    replan = _first_replan_status(s2)
    return {
        'bag_truncated': s1.truncated,
        'bag_messages_read': int(sum(s1.counts.values())),
        'bag_read_to_s_before_kill': (kill_ns - last_log) * 1e-9,
        'planner_timeout_output_after_s': (timeout_ns - kill_ns) * 1e-9,
        'planner_timeout_before_the_new_plant': bool(timeout_ns < first_state),
        'first_answer_after_first_state_s': (
            float(s2.command_log[answers][0]) - first_state) * 1e-9 if answers.any() else None,
        # the first plan in the bag, from a state of the new plant: which of them reached the
        # planner first depends on when its subscription matched the new publisher, which
        # the bag cannot see
        'first_replan_on_a_new_state': source is not None
        and source in set(int(v) for v in s2.state_stamp),
        'first_replan_cold': replan is not None and replan.values.get('cold_start') == 'true',
        'new_states_left_unanswered': None if before is None or after is None
        else after - before,
        'restart_to_upright_s': _recovered(s2, restart_ns, first_state),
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
        marks['cont'] = time.time_ns()  # before the signal: every later command is resumed
        planner.send_signal(signal.SIGCONT)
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
    recorded = simulator_parameters(s1.metadata)
    step_s = s1.task.dt / float(recorded.get('time_scale', 1.0))
    bound = zero_bound_s(timeout, step_s,
                         float(recorded.get('diagnostics_period', DIAGNOSTICS_PERIOD)))
    logs = loop.logs()
    planner_log = next((v for k, v in logs.items() if k == f'{names.PLANNER_NODE}-2'), '')
    return {
        'task': task, 'load_average': load, 'command_timeout_s': timeout,
        'zero_bound_s': bound,
        'stall': stall_figures(s1, marks['stop'], marks['cont'], timeout,
                               marks['kill_planner'], bound),
        'planner_kill': planner_kill_figures(s1, marks['kill_planner'], marks['planner_ready'],
                                             timeout, marks['kill_sim'], bound),
        'simulator_kill': simulator_kill_figures(s1, s2, marks['kill_sim'],
                                                 marks['restart_sim'], planner_log),
        'exit_codes_at_the_end': codes, 'tracebacks': tracebacks(logs),
    }


__all__ = ['planner_kill_figures', 'run_faults', 'simulator_kill_figures', 'stall_figures',
           'zero_bound_s']
