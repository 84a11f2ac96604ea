"""The faults part's figures on made-up bags: each check passes on a working loop and fails
on the broken behaviour it is there for (no nodes; the smoke run is test/ros/test_reliability.py).

The made-up loop: a state every 50 ms stamped with its log time, a command answering each
one 5 ms later, a simulator status every 100 ms computed as the simulator does (zero input
once ``command_timeout`` has passed since the last command it took).
"""
from __future__ import annotations

import numpy as np
import pytest

from i2c_ros import tasks
from i2c_ros.analysis.scan import Scan
from i2c_ros.analysis.track import Status
from i2c_ros.reliability.faults import (
    planner_kill_figures,
    simulator_kill_figures,
    stall_figures,
    zero_bound_s,
)
from i2c_ros.wire import names

S = 10**9
TIMEOUT = 0.5
STEP, PERIOD = 0.05, 0.1
BOUND = zero_bound_s(TIMEOUT, STEP, PERIOD)


def _scan(states: np.ndarray, commands: list[tuple[int, int]],
          statuses: list[Status]) -> Scan:
    s = Scan('made-up.mcap', tasks.pendulum())
    s.state_log = s.state_stamp = np.asarray(states, np.int64)
    s.states = np.zeros((len(states), 2))  # upright throughout
    s.command_log = np.array([c[0] for c in commands], np.int64)
    s.command_stamp = np.array([c[1] for c in commands], np.int64)
    s.commands = np.ones((len(commands), 1))
    s.statuses = statuses
    return s


def _simulator(commands: list[tuple[int, int]], end_ns: int, timeout_s: float = TIMEOUT,
               stale_input: bool = False, zero_input: bool = True) -> list[Status]:
    """Statuses every PERIOD of a simulator that takes commands not older than the timeout.

    ``stale_input``: it takes stale commands too; ``zero_input=False``: it keeps the held
    input after its timeout.
    """
    out, taken, refused, i = [], None, 0, 0
    for t in range(0, end_ns, int(PERIOD * S)):
        while i < len(commands) and commands[i][0] < t:
            log, stamp = commands[i]
            if stale_input or log - stamp <= TIMEOUT * S:
                taken = log
            else:
                refused += 1
            i += 1
        age = -1.0 if taken is None else (t - taken) / S
        # the simulator zeroes at its first step after the timeout
        timed_out = taken is None or age > timeout_s + STEP
        u = 0.0 if timed_out and zero_input else 1.0
        out.append(Status(t / S, f'/i2c_ros/{names.SIMULATOR_STATUS}', 1 if timed_out else 0,
                          {'timed_out': str(timed_out).lower(), 'command_age': f'{age:.3f}',
                           'input': f'{u}', 'untrusted_command_stamps': str(refused)}))
    return out


def _answers(states: np.ndarray, start_ns: float, end_ns: float) -> list[tuple[int, int]]:
    return [(int(x) + 5 * 10**6, int(x)) for x in states if start_ns <= x < end_ns]


# ---------------------------------------------------------------- planner killed

KILL, RESTART, END = 10 * S, 14 * S, 20 * S


def _planner_kill(**simulator: object) -> dict:
    states = np.arange(0, END, STEP * S)
    old = _answers(states, 0, KILL)
    old.append((KILL + 5 * 10**6, KILL - 45 * 10**6))  # in flight at the kill
    commands = sorted(old + _answers(states, RESTART, END))
    s = _scan(states, commands, _simulator(commands, END, **simulator))  # type: ignore[arg-type]
    return planner_kill_figures(s, KILL, RESTART, TIMEOUT, END, BOUND)


def test_a_planner_kill_zeroes_in_time_and_holds_zero_until_the_new_planner():
    r = _planner_kill()
    assert TIMEOUT < r['command_age_when_zeroed_s'] <= BOUND and r['zero_within_command_timeout']
    assert r['zero_held_until_new_planner']
    # a command in flight at the kill is the old planner's, not the new one's first
    assert r['kill_to_first_command_s'] == pytest.approx(4.005)


@pytest.mark.parametrize(('simulator', 'failing'), [
    ({'timeout_s': 2 * TIMEOUT}, 'zero_within_command_timeout'),  # a timeout twice too long
    ({'timeout_s': 0.3}, 'zero_within_command_timeout'),  # zero before command_timeout
    ({'timeout_s': 100.0}, 'zero_within_command_timeout'),  # never
    ({'zero_input': False}, 'zero_held_until_new_planner'),  # timed out, input kept
])
def test_a_planner_kill_check_fails_on_a_broken_simulator(simulator, failing):
    assert not _planner_kill(**simulator)[failing]


# ---------------------------------------------------------------- stall

STOP, CONT = 10 * S, 12 * S


def _stall(end_ns: int = END, **simulator: object) -> dict:
    states = np.arange(0, END, STEP * S)
    commands = _answers(states, 0, STOP)
    # after the resume: the states of the stall answered late (stale), then fresh ones
    commands += [(CONT + i * 10**6, int(x)) for i, x in enumerate(
        states[(states >= STOP) & (states < CONT - 0.6 * S)][-5:])]
    commands += _answers(states, CONT + 0.1 * S, END)
    s = _scan(states, commands, _simulator(commands, END, **simulator))  # type: ignore[arg-type]
    return stall_figures(s, STOP, CONT, TIMEOUT, end_ns, BOUND)


def test_a_stall_zeroes_refuses_the_stale_commands_and_holds_zero():
    r = _stall()
    assert r['stale_commands_arrived'] == 5 and r['stale_commands_refused'] == 5
    assert r['zero_within_command_timeout'] and r['zero_input_while_stalled']
    assert r['first_takeable_command_after_resume_s'] == pytest.approx(0.105)


def test_stale_commands_count_up_to_the_last_simulator_status():
    # the window ends between the stale commands' arrival and the status that counts them
    r = _stall(end_ns=CONT + int(0.05 * S))
    assert r['stale_commands_arrived'] == r['stale_commands_refused'] == 0


def test_a_stall_check_fails_when_a_stale_command_is_taken():
    r = _stall(stale_input=True)
    assert r['stale_commands_refused'] < r['stale_commands_arrived']
    assert not r['zero_input_while_stalled']


def test_a_stall_check_fails_without_zero_input():
    assert not _stall(zero_input=False)['zero_input_while_stalled']
    assert not _stall(timeout_s=100.0)['zero_within_command_timeout']


# ---------------------------------------------------------------- simulator killed

SIM_KILL, SIM_RESTART = 10 * S, 13 * S
FIRST = 14 * S  # the new simulator's first state
LOG = f'[WARN] [{(SIM_KILL + 0.5 * S) / S:.9f}] [planner_node]: no state for 0.50 s\n'


def _planner(t_s: float, level: int, replans: int, cold: bool, unanswered: int = 5) -> Status:
    """A planner status; ``unanswered``: the states it took minus those it answered."""
    states = 1000 + replans
    return Status(t_s, f'/planner_node: {names.PLANNER_STATUS}', level,
                  {'replans': str(replans), 'cold_start': str(cold).lower(),
                   'states': str(states), 'commands': str(states - unanswered)})


RESTARTED = [_planner(14.0, 1, 110, False, 2), _planner(15.2, 0, 111, True),
             _planner(15.3, 0, 112, False)]
"""The timed-out planner's status (2 states never answered before), then its cold replan's
after 3 more states (the new plant's, before the cold plan), then a warm one."""


def _simulator_kill(planner: list[Status] = RESTARTED, source: float = FIRST,
                    log: str = LOG) -> dict:
    s1 = _scan(np.arange(0, SIM_KILL - 0.3 * S, STEP * S), [],
               [_planner(9.5, 0, 100, False, 2)])
    s1.truncated, s1.counts = True, {'state': 1}
    states = np.arange(FIRST, 20 * S, STEP * S)
    s2 = _scan(states, _answers(states, FIRST + 0.2 * S, 20 * S), planner)
    s2.plan_stamp = [int(source), int(FIRST + 1.2 * S)]
    return simulator_kill_figures(s1, s2, SIM_KILL, SIM_RESTART, log)


def test_a_simulator_restart_gets_a_cold_plan_on_a_new_state_and_no_old_command():
    r = _simulator_kill()
    assert r['bag_truncated'] and r['bag_read_to_s_before_kill'] == pytest.approx(0.35)
    assert r['planner_timeout_before_the_new_plant']
    assert r['first_replan_cold'] and r['first_replan_on_a_new_state']
    assert r['new_states_left_unanswered'] == 3
    # without statuses of the timed-out planner (a status per replan only)
    assert _simulator_kill(RESTARTED[1:])['first_replan_cold']


@pytest.mark.parametrize(('change', 'failing'), [
    ({'planner': [RESTARTED[0], _planner(15.2, 0, 111, False)]},
     'first_replan_cold'),  # warm from the plan of before the timeout
    ({'planner': [RESTARTED[0], _planner(15.2, 0, 113, True)]},
     'first_replan_cold'),  # the first replan's status is not in the bag
    ({'planner': RESTARTED[:1]}, 'first_replan_cold'),  # no replan
    ({'planner': [_planner(t.t, t.level, int(t.values['replans']),
                           t.values['cold_start'] == 'true', 2) for t in RESTARTED]},
     'new_states_left_unanswered'),  # every state answered: the old plan answered them
    ({'source': FIRST - 2 * S}, 'first_replan_on_a_new_state'),  # from an old-plant state
    ({'log': ''}, 'planner_timeout_before_the_new_plant'),  # no timeout output
    ({'log': LOG.replace(f'{(SIM_KILL + 0.5 * S) / S:.9f}', f'{(FIRST + S) / S:.9f}')},
     'planner_timeout_before_the_new_plant'),  # the timeout after the new plant started
])
def test_a_simulator_restart_check_fails_on_the_broken_behaviour(change, failing):
    value = _simulator_kill(**change)[failing]
    assert value == 0 if failing == 'new_states_left_unanswered' else value is False
