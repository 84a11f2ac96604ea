"""One pass over a simulator bag for the harness: every state, command and status, in full.

Unlike :mod:`i2c_ros.analysis.analyze` (bounded memory, decimated), :func:`scan` keeps each
message's times, so that the harness can cut a run at its faults. Times are the bag's:
*log time* (the simulator's receive or publish time) and *stamp* (``header.stamp``, the
MCAP publish time; a command's stamp is that of the state it answers). A bag cut short
(a killed recorder) is read up to its last complete chunk (``truncated``).
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from i2c_ros import tasks
from i2c_ros.analysis.analyze import UPRIGHT_HOLD_S, UPRIGHT_THRESHOLD, wrap_angle
from i2c_ros.bag.reader import BagError, open_bag
from i2c_ros.wire import names
from i2c_ros.wire.decode import MessageError, command_from_msg, state_from_msg


@dataclass
class Status:
    """One ``DiagnosticStatus`` as recorded: log time (s), name and values."""

    t: float
    name: str
    level: int
    values: dict[str, str]


@dataclass
class Scan:
    """A bag's messages as arrays (module docstring); times in ns unless stated."""

    path: str
    truncated: bool = False
    counts: dict[str, int] = field(default_factory=dict)
    state_log: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    state_stamp: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    states: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    command_log: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    command_stamp: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    commands: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    bad_commands: int = 0
    plan_stamp: list[int] = field(default_factory=list)
    statuses: list[Status] = field(default_factory=list)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)

    def last_status(self, name: str, before_ns: float = math.inf) -> dict[str, str]:
        """The values of the last status ``name`` logged before ``before_ns`` ({} if none)."""
        found: dict[str, str] = {}
        for s in self.statuses:
            if s.name.endswith(name) and s.t * 1e9 < before_ns:
                found = s.values
        return found

    def summary(self) -> dict[str, Any]:
        """The simulator's summary record (JSON values decoded; {} for a bag cut short)."""
        record = self.metadata.get(names.SIMULATOR_SUMMARY, {})
        out: dict[str, Any] = {}
        for k, v in record.items():
            try:
                out[k] = json.loads(v)
            except ValueError:
                out[k] = v
        return out

    def round_trip_ms(self) -> np.ndarray:
        """Each stamped command's log time minus its stamp (the state it answers), in ms."""
        stamped = self.command_stamp > 0
        return (self.command_log[stamped] - self.command_stamp[stamped]) * 1e-6

    def non_finite_commands(self) -> int:
        """Recorded commands with a NaN or infinite effort."""
        return int(np.sum(~np.all(np.isfinite(self.commands), axis=1))) \
            if self.commands.size else 0


def scan(path: Path, task_name: str) -> Scan:
    """Read every message of the bag at ``path`` (a task ``task_name`` run); see :class:`Scan`."""
    task = tasks.make(task_name)
    reader = open_bag(path)
    out = Scan(str(path))
    out.metadata = reader.read_metadata()
    state_rows: list[tuple[int, int, np.ndarray]] = []
    command_rows: list[tuple[int, int, np.ndarray]] = []
    for m in reader.messages():
        out.counts[m.key] = out.counts.get(m.key, 0) + 1
        try:
            if m.key == names.STATE_TOPIC:
                state_rows.append((m.log_time, m.publish_time, state_from_msg(task, m.message)))
            elif m.key == names.COMMAND_TOPIC:
                msg = m.message
                header = getattr(msg, 'header', None)
                stamp = 0 if header is None else header.stamp.sec * 10**9 + header.stamp.nanosec
                u = np.array(msg.effort if hasattr(msg, 'effort') else command_from_msg(task, msg),
                             dtype=float)
                command_rows.append((m.log_time, stamp, u))
            elif m.key == names.PLAN_TOPIC:
                out.plan_stamp.append(m.publish_time)
            elif m.key == names.DIAGNOSTICS_TOPIC.lstrip('/'):
                for s in m.message.status:
                    out.statuses.append(Status(m.log_time * 1e-9, s.name, int.from_bytes(
                        s.level, 'little') if isinstance(s.level, bytes) else int(s.level),
                        {kv.key: kv.value for kv in s.values}))
        except (BagError, MessageError, ValueError):
            if m.key == names.COMMAND_TOPIC:
                out.bad_commands += 1
    out.truncated = reader.truncated
    out.metadata.update(reader.metadata)
    if state_rows:
        out.state_log = np.array([r[0] for r in state_rows], np.int64)
        out.state_stamp = np.array([r[1] for r in state_rows], np.int64)
        out.states = np.stack([r[2] for r in state_rows])
    if command_rows:
        out.command_log = np.array([r[0] for r in command_rows], np.int64)
        out.command_stamp = np.array([r[1] for r in command_rows], np.int64)
        width = max(len(r[2]) for r in command_rows)
        out.commands = np.array([np.resize(r[2], width) if len(r[2]) else np.full(width, np.nan)
                                 for r in command_rows])
    return out


def upright_from(s: Scan, task_name: str, start_ns: int) -> float | None:
    """Seconds from ``start_ns`` (log time) to the first upright state that stays upright.

    Upright as in :mod:`i2c_ros.analysis.analyze`: ``|theta| < 0.2 rad`` for at least 1 s (or to
    the end of the bag); ``None`` when it never is.
    """
    index = tasks.make(task_name).upright_index
    if index is None or not s.state_log.size:
        return None
    after = s.state_log >= start_ns
    t = s.state_log[after]
    theta = np.abs([wrap_angle(v) for v in s.states[after, index]])
    run_start: int | None = None
    for i, ok in enumerate(theta < UPRIGHT_THRESHOLD):
        if not ok:
            run_start = None
            continue
        if run_start is None:
            run_start = i
        if (t[i] - t[run_start]) * 1e-9 >= UPRIGHT_HOLD_S or i == len(t) - 1:
            return float((t[run_start] - start_ns) * 1e-9)
    return None


def upright_at_end(s: Scan, task_name: str, hold_s: float = 1.0) -> bool:
    """Whether every state of the last ``hold_s`` seconds is upright."""
    index = tasks.make(task_name).upright_index
    if index is None or not s.state_log.size:
        return False
    last = s.state_log >= s.state_log[-1] - int(hold_s * 1e9)
    theta = np.abs([wrap_angle(v) for v in s.states[last, index]])
    return bool(np.all(theta < UPRIGHT_THRESHOLD))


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


def running_cost(s: Scan, task_name: str) -> float:
    """The closed-loop cost of the recorded states with their held commands.

    A simplified :mod:`i2c_ros.analysis.analyze` cost for per-run comparison: each state with
    the last command logged before the next state (zero before the first), every state one
    step (the simulator records every step).
    """
    task = tasks.make(task_name)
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


__all__ = ['Scan', 'Status', 'answered_gap_s', 'as_dict', 'running_cost', 'scan',
           'upright_at_end', 'upright_from']
