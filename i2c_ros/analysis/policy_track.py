"""The policy path of a recorded run: ``policy`` messages and the simulator's applied inputs.

Used by :class:`i2c_ros.analysis.analyze.Analyzer` (no ROS). Definitions:

Policy latency
    A ``policy`` message's log time (received at the simulator) minus its start stamp (the
    stamp of the state it was solved from, header fields 1-2 of docs/policy.md), in ms:
    for the policy path what the command latency is for commands (the solve included).
Applied input
    In ``control_source: policy`` the simulator records ``applied_input`` before each state
    it publishes: the input it applied from the previous state. While a state is pending,
    the last applied input logged after it is the input held from that state (it replaces
    the held command of the analysis); a state without one (``control_source: command``)
    keeps the held command.
"""
from __future__ import annotations

from collections.abc import Callable, Iterable

import numpy as np

from i2c_ros.analysis.stats import Reservoir
from i2c_ros.bag.reader import BagMessage
from i2c_ros.tasks import Task
from i2c_ros.wire.decode import command_from_msg

_NS = 1_000_000_000


class PolicyTrack:
    """Counts and latencies of the policy path (module docstring).

    ``task_of(joint_names)``: the task of an applied input's joints, or ``None``.
    """

    def __init__(self, reservoir_size: int,
                 task_of: Callable[[Iterable[str]], Task | None]) -> None:
        self._task_of = task_of
        self.policy_count = 0
        self.applied_count = 0
        self.pending: np.ndarray | None = None
        """The last applied input logged since the pending state (``None``: none)."""
        self._latency = Reservoir(reservoir_size)

    def on_policy(self, m: BagMessage) -> None:
        """Take a ``policy`` message (only its start stamp is read)."""
        self.policy_count += 1
        data = m.message.data
        if len(data) < 3:
            raise ValueError(f'policy message of {len(data)} values has no start stamp')
        start = int(data[1]) * _NS + int(data[2])
        self._latency.add((m.log_time - start) / 1e6)

    def on_applied(self, m: BagMessage) -> None:
        """Take an ``applied_input`` message."""
        task = self._task_of(m.message.name)
        if task is not None:
            self.pending = command_from_msg(task, m.message)
            self.applied_count += 1

    def summary(self) -> dict[str, object]:
        """The summary's keys of the policy path."""
        return {'policy_count': self.policy_count,
                'applied_input_count': self.applied_count,
                'policy_latency_ms_p50': self._latency.percentile(50),
                'policy_latency_ms_p99': self._latency.percentile(99)}


__all__ = ['PolicyTrack']
