"""The policy path of a recorded run: ``policy`` messages and the simulator's applied inputs.

A part of :class:`i2c_ros.analysis.analyze.Analyzer` (no ROS). Definitions:

Policy latency
    A ``policy`` message's log time (received at the simulator) minus its start stamp (the
    stamp of the state it was solved from, header fields 1-2 of docs/policy.md), in ms:
    for the policy path what the command latency is for commands (the solve included).
Applied input
    In ``control_source: policy`` the simulator records ``applied_input`` before each state
    it publishes: the input it applied from the previous state. While a state is pending,
    the last applied input logged after it is the input held from that state (it replaces
    the held command of the cost, :mod:`~i2c_ros.analysis.cost_track`); a state without
    one (``control_source: command``) keeps the held command.

``policy_count`` counts every ``policy`` message, ``applied_input_count`` the applied
inputs read.
"""
from __future__ import annotations

import numpy as np

from i2c_ros.analysis.stats import Reservoir
from i2c_ros.analysis.track import Track
from i2c_ros.bag.reader import BagMessage
from i2c_ros.wire import names


class PolicyTrack(Track):
    """Counts and latencies of the policy path (module docstring)."""

    def __init__(self, reservoir_size: int = 100_000) -> None:
        self.policy_count = 0
        self.applied_count = 0
        self._latency = Reservoir(reservoir_size)

    def on_message(self, m: BagMessage, role: str) -> None:
        """Count every ``policy`` message, readable or not."""
        if role == names.POLICY_TOPIC:
            self.policy_count += 1

    def on_policy(self, log_ns: int, start_ns: int) -> None:
        """Take a ``policy`` message's log time and start stamp."""
        self._latency.add((log_ns - start_ns) / 1e6)

    def on_applied(self, log_ns: int, u: np.ndarray) -> None:
        """Count an applied input."""
        self.applied_count += 1

    def summary(self) -> dict[str, object]:
        """The summary's keys of the policy path."""
        return {'policy_count': self.policy_count,
                'applied_input_count': self.applied_count,
                'policy_latency_ms_p50': self._latency.percentile(50),
                'policy_latency_ms_p99': self._latency.percentile(99)}


__all__ = ['PolicyTrack']
