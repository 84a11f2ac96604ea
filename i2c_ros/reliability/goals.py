"""Bad goals into a running arm: the planner refuses each, control holds the good goal.

One UR5 closed loop (``ur5_reach``, its shipped parameter file, recording). After
``settle_s`` the fuzzer (:mod:`i2c_ros.ros.fuzz_publisher`) sends one good point goal
(:data:`GOOD_GOAL`, the URDF's root frame); ``reach_s`` later, while the arm holds it,
``count`` bad goals at ``rate`` Hz on ``goal_pose`` and ``goal_joints``, every kind of
:mod:`i2c_ros.ros.goal_fuzz` in turn. Measured from the bag and the logs:

- how the planner took them: the change of its ``rejected_goals`` and ``goals`` counters
  over the fuzz (its last status before and after); a bad goal taken is a defect, and the
  rest of those sent were dropped by the goal subscription's depth-1 queue (a newer goal
  replaced them before the planning thread took one);
- the good goal: the time from its publication to reaching it (first state within the tolerances of
  :mod:`i2c_ros.analysis.goal_track` from which the states stay within them until the fuzz),
  its error at the last state before the fuzz, the largest error during the fuzz, the error
  at the end, and whether it is reached at the end;
- the command: the largest change between consecutive commands (any joint, N m) during
  the fuzz and in the :data:`QUIET_S` before it (the hold, no goal arriving), and the
  longest time without a command answering one of the simulator's states during the fuzz;
- non-finite commands, tracebacks, whether both nodes are alive and stop cleanly.
"""
from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from i2c_ros.analysis.goal_track import TOLERANCE_M
from i2c_ros.analysis.scan import Scan, scan
from i2c_ros.evaluation.machine import load_text
from i2c_ros.planner.goals import goal_error, pose_goal
from i2c_ros.reliability.bagscan import answered_gap_s, counter_change, planner_counter
from i2c_ros.reliability.fuzz import fuzzer
from i2c_ros.reliability.loop import Loop, Progress, tracebacks
from i2c_ros.wire import names

GOOD_GOAL = (0.45, 0.20, 0.35)
"""The good goal (m, the UR5's root frame): the first goal of ``config/ur5_goals.yaml``."""
TASK = 'ur5_reach'
QUIET_S = 2.5
"""The hold before the fuzz whose command steps the fuzz's are set beside (s)."""


def _errors(s: Scan, start_ns: float, end_ns: float) -> tuple[np.ndarray, np.ndarray]:
    """Log times and position errors (m) to :data:`GOOD_GOAL` of the states in a window."""
    goal = pose_goal(list(GOOD_GOAL), None, '')
    keep = (s.state_log >= start_ns) & (s.state_log < end_ns)
    errors = np.array([goal_error(s.task, goal, x)[0] if np.all(np.isfinite(x)) else math.inf
                       for x in s.states[keep]])
    return s.state_log[keep], errors


def _max_step(s: Scan, start_ns: float, end_ns: float) -> float | None:
    """The largest change between consecutive commands logged in a window (N m)."""
    u = s.commands[(s.command_log >= start_ns) & (s.command_log < end_ns)]
    u = u[np.all(np.isfinite(u), axis=1)] if u.size else u
    return float(np.max(np.abs(np.diff(u, axis=0)))) if len(u) > 1 else None


def _good_goal(s: Scan, marks: dict[str, int], end_ns: float) -> dict[str, Any]:
    t, e = _errors(s, marks['good'], end_ns)
    before = t < marks['fuzz']
    during = (t >= marks['fuzz']) & (t < marks['fuzz_end'])
    outside = np.flatnonzero(before & (e > TOLERANCE_M))
    first_held = outside[-1] + 1 if outside.size else 0
    reached = bool(before.any() and first_held < before.sum())
    return {'position': list(GOOD_GOAL), 'tolerance_m': TOLERANCE_M,
            'time_to_reach_s': float((t[first_held] - marks['good']) * 1e-9) if reached else None,
            'error_before_fuzz_m': float(e[before][-1]) if before.any() else None,
            'max_error_during_fuzz_m': float(e[during].max()) if during.any() else None,
            'error_at_end_m': float(e[-1]) if e.size else None,
            'reached_at_end': bool(e.size and e[-1] <= TOLERANCE_M)}


def run_goals(work_dir: Path, domain_id: int, count: int = 500, rate: float = 50.0,
              settle_s: float = 8.0, reach_s: float = 5.0, seed: int = 0,
              quiet: bool = False) -> dict[str, Any]:
    """The run of the module docstring; returns its figures."""
    say = Progress('goals', quiet)
    load = [load_text()]
    loop = Loop(TASK, domain_id, work_dir / 'logs')
    bag = work_dir / f'goals-{TASK}.mcap'
    marks: dict[str, int] = {}
    try:
        say(f'{TASK} closed loop; load {load[0]}')
        planner = loop.start_planner()
        sim = loop.start_simulator(bag)
        time.sleep(settle_s)
        say(f'good goal {list(GOOD_GOAL)}')
        good = fuzzer(loop, ['goal', TASK, *(str(v) for v in GOOD_GOAL)], 60.0)
        marks['good'] = int(good.get('published_ns', time.time_ns()))
        time.sleep(reach_s)
        loop.check_alive(planner, sim)
        say(f'{count} bad goals at {rate:g} Hz')
        marks['fuzz'] = time.time_ns()
        sent = fuzzer(loop, ['goals', str(count), str(seed), str(rate), TASK],
                      count / rate + 60.0)
        marks['fuzz_end'] = time.time_ns()
        time.sleep(3.0)
        alive = planner.poll() is None and sim.poll() is None
    finally:
        codes = loop.close()
    s = scan(bag, TASK)
    end = float(s.state_log[-1]) + 1 if s.state_log.size else math.inf
    after = marks['fuzz_end'] + 2 * 10**9
    refused = counter_change(s, names.REJECTED_GOALS, marks['fuzz'], after)
    taken = counter_change(s, names.GOALS_ACCEPTED, marks['fuzz'], after)
    load.append(load_text())
    return {
        'task': TASK, 'seed': seed, 'rate_hz': rate, 'load_average': load,
        'good_goal_sent': good, 'bad_goals': sent,
        'refused_by_planner': refused, 'taken_by_planner': taken,
        'dropped_by_the_queue': max(0, int(sent.get('sent', 0)) - refused - taken),
        'good_goal': _good_goal(s, marks, end),
        'max_command_step_during_fuzz_nm': _max_step(s, marks['fuzz'], marks['fuzz_end']),
        'max_command_step_in_the_hold_before_nm': _max_step(s, marks['fuzz'] - QUIET_S * 1e9,
                                                    marks['fuzz']),
        'control_lost_during_fuzz_s': answered_gap_s(s, marks['fuzz'], marks['fuzz_end']),
        'solver_failures': planner_counter(s, 'solver_failures', math.inf),
        'non_finite_commands': s.non_finite_commands(),
        'nodes_alive_at_the_end': alive, 'exit_codes': codes,
        'tracebacks': tracebacks(loop.logs())}


__all__ = ['GOOD_GOAL', 'run_goals']
