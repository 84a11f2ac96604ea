"""The harness's figures of a scanned bag: upright, control lost, cost, status values.

The bag is read by :func:`i2c_ros.analysis.scan.scan` (the analysis's one pass, every
message kept); the goal rules are those of :mod:`i2c_ros.tasks.outcome`. Times are the
scan's log times (ns): the harness marks its faults on the same clock.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from i2c_ros.analysis.scan import Scan
from i2c_ros.tasks import outcome
from i2c_ros.wire import names


def planner_counter(s: Scan, key: str, before_ns: float) -> int:
    """The planner's counter ``key`` in its last status logged before ``before_ns`` (0 without)."""
    return int(s.last_status(names.PLANNER_STATUS, before_ns).get(key, 0))


def counter_change(s: Scan, key: str, start_ns: float, end_ns: float) -> int:
    """How much the planner's counter ``key`` grew between its statuses before two times."""
    return planner_counter(s, key, end_ns) - planner_counter(s, key, start_ns)


def upright_from(s: Scan, start_ns: int) -> float | None:
    """Seconds from ``start_ns`` (log time) to the time to upright of the states after it.

    :func:`~i2c_ros.tasks.outcome.first_held` over the states logged from ``start_ns`` on:
    upright for ``UPRIGHT_HOLD_S`` or to the end of the bag; ``None`` when they never are,
    or for a task without an upright coordinate.
    """
    if s.task.upright_index is None or not s.state_log.size:
        return None
    after = s.state_log >= start_ns
    t = (s.state_log[after] - start_ns) * 1e-9
    return outcome.first_held(t, outcome.upright_states(s.task, s.states[after]))


def upright_at_end(s: Scan) -> bool:
    """Whether the states are upright through the bag's last ``UPRIGHT_HOLD_S`` (log time)."""
    if s.task.upright_index is None or not s.state_log.size:
        return False
    t = (s.state_log - s.state_log[0]) * 1e-9
    return outcome.held_to_end(t, outcome.upright_states(s.task, s.states))


def max_angle_from_upright(s: Scan, start_ns: float, end_ns: float) -> float | None:
    """The largest ``|theta|`` (the upright coordinate, wrapped) logged in ``[start, end)``."""
    sel = (s.state_log >= start_ns) & (s.state_log < end_ns)
    if s.task.upright_index is None or not sel.any():
        return None
    return float(outcome.angle_from_upright(s.task, s.states[sel]).max())


def answered_gap_s(s: Scan, start_ns: int = 0, end_ns: float = math.inf) -> float:
    """The longest time (log time) between two commands answering the bag's own states.

    Commands are matched to states by stamp; the gap runs from ``start_ns`` to the first
    such command and between consecutive ones up to ``end_ns``: how long control was lost.
    """
    own = np.isin(s.command_stamp, s.state_stamp)
    t = s.command_log[own & (s.command_log >= start_ns) & (s.command_log <= end_ns)]
    if not t.size:
        return math.inf
    edges = np.concatenate([[max(start_ns, int(s.state_log[0]) if s.state_log.size else 0)],
                            t])
    return float(np.max(np.diff(edges)) * 1e-9) if edges.size > 1 else 0.0


def running_cost(s: Scan) -> float:
    """The closed-loop cost of the recorded states with their held commands.

    A simplified :mod:`i2c_ros.analysis.cost_track` cost for per-run comparison: each state
    with the last command logged before the next state (zero before the first), every
    state one step (the simulator records every step).
    """
    task = s.task
    if not s.state_log.size:
        return math.nan
    u = np.zeros((len(s.state_log), task.nu))
    if s.command_log.size:
        held = np.searchsorted(s.command_log, s.state_log[1:], side='right') - 1
        ok = held >= 0
        u[:-1][ok] = np.nan_to_num(s.commands[held[ok], :task.nu])
        u[-1] = np.nan_to_num(s.commands[-1, :task.nu])
    e = task.features(s.states, u) - task.z_target
    return float(np.einsum('ti,ij,tj->', e, task.W, e))


def as_dict(values: dict[str, str], *keys: str) -> dict[str, Any]:
    """``keys`` of a status's values as numbers where they parse (else the text)."""
    out: dict[str, Any] = {}
    for k in keys:
        v = values.get(k)
        try:
            out[k] = float(v) if v is not None and '.' in v else int(v) if v is not None else None
        except ValueError:
            out[k] = v
    return out


__all__ = ['answered_gap_s', 'as_dict', 'counter_change', 'max_angle_from_upright',
           'planner_counter', 'running_cost', 'upright_at_end', 'upright_from']
