"""A bag's states, commands, plans and statuses in full, for the reliability harness.

Unlike the analysis (:mod:`i2c_ros.analysis.analyze`: bounded memory, decimated), a
:class:`Scan` keeps every message's times, so that the harness can cut a run at its
faults. It is read by the same pass (:mod:`~i2c_ros.analysis.bag_pass`), with the task
given. Times are the bag's, in ns: *log time* (the simulator's receive or publish time)
and *stamp* (``header.stamp``; a command's stamp is that of the state it answers, 0 when
it has none); a status's time is its log time in seconds. Commands include those that
failed their checks (a non-finite effort, say), with their efforts as recorded. A bag
cut short (a killed recorder) is read up to its last complete chunk (``truncated``).
"""
from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from i2c_ros.analysis.bag_pass import BagPass
from i2c_ros.analysis.track import Command, Plan, State, Status, Track
from i2c_ros.bag.reader import BagMessage, open_bag
from i2c_ros.tasks import Task
from i2c_ros.wire import names


@dataclass
class Scan:
    """A bag's messages as arrays (module docstring); times in ns unless stated."""

    path: str
    task: Task
    truncated: bool = False
    counts: dict[str, int] = field(default_factory=dict)
    """Messages per topic role (``state``, ``command``, ...), read or not."""
    state_log: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    state_stamp: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    states: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    command_log: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    command_stamp: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    commands: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    """One row per command, padded to the widest (an empty command is a row of NaN)."""
    plan_stamp: list[int] = field(default_factory=list)
    statuses: list[Status] = field(default_factory=list)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)

    def last(self, name: str, before_ns: float = math.inf) -> Status | None:
        """The last status ``name`` logged before ``before_ns`` (``None`` if none)."""
        return next((s for s in reversed(self.statuses)
                     if s.name.endswith(name) and s.t * 1e9 < before_ns), None)

    def last_status(self, name: str, before_ns: float = math.inf) -> dict[str, str]:
        """The values of the last status ``name`` logged before ``before_ns`` ({} if none)."""
        found = self.last(name, before_ns)
        return {} if found is None else found.values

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


class ScanTrack(Track):
    """Keeps every record of the pass for a :class:`Scan`."""

    def __init__(self) -> None:
        self.counts: dict[str, int] = {}
        self.states: list[State] = []
        self.commands: list[Command] = []
        self.plan_stamp: list[int] = []
        self.statuses: list[Status] = []

    def on_message(self, m: BagMessage, role: str) -> None:
        """Count every message by its role."""
        self.counts[role] = self.counts.get(role, 0) + 1

    def on_state(self, s: State) -> None:
        """Keep the state."""
        self.states.append(s)

    def on_command(self, c: Command) -> None:
        """Keep the command."""
        self.commands.append(c)

    def on_rejected_command(self, c: Command) -> None:
        """Keep a command that failed its checks, with its efforts as recorded."""
        self.commands.append(c)

    def on_plan(self, p: Plan) -> None:
        """Keep the plan's stamp."""
        self.plan_stamp.append(p.stamp_ns())

    def on_statuses(self, t: float, statuses: Sequence[Status]) -> None:
        """Keep every status."""
        self.statuses.extend(statuses)

    def scan(self, path: str, task: Task, truncated: bool,
             metadata: dict[str, dict[str, str]]) -> Scan:
        """The :class:`Scan` of what was kept."""
        out = Scan(path, task, truncated, dict(self.counts), plan_stamp=list(self.plan_stamp),
                   statuses=list(self.statuses), metadata=metadata)
        if self.states:
            out.state_log = np.array([s.log_ns for s in self.states], np.int64)
            out.state_stamp = np.array([s.stamp_ns for s in self.states], np.int64)
            out.states = np.stack([s.x for s in self.states])
        if self.commands:
            out.command_log = np.array([c.log_ns for c in self.commands], np.int64)
            out.command_stamp = np.array([c.stamp_ns for c in self.commands], np.int64)
            width = max(len(c.u) for c in self.commands)
            out.commands = np.array([np.resize(c.u, width) if len(c.u) else
                                     np.full(width, np.nan) for c in self.commands])
        return out


def scan(path: str | os.PathLike[str], task_name: str) -> Scan:
    """Read every message of the bag at ``path``, a run of the task ``task_name``.

    Raises :class:`~i2c_ros.bag.reader.BagError` for a bag that cannot be read and
    :class:`~i2c_ros.tasks.TaskError` for an unknown task.
    """
    if not task_name:
        raise ValueError('a scan needs the name of the run\'s task')
    reader = open_bag(path)
    record = ScanTrack()
    bag_pass = BagPass([record], task_name=task_name)
    bag_pass.read(reader, path)
    task = bag_pass.task
    if task is None:
        raise ValueError(f'task {task_name!r} could not be made')
    return record.scan(str(path), task, reader.truncated, bag_pass.metadata)


__all__ = ['Scan', 'ScanTrack', 'scan']
