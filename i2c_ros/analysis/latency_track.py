"""The round trip of the commands in a bag, from the bag's own log times.

Round trip (``round_trip_ms_*``)
    A command's log time minus the log time of the state it answers (the recorded state
    whose stamp is the command's stamp), in ms, over every command: the state published
    by the simulator -> the command received by it. Commands whose state is not in the
    bag (among the last 4096 states) are counted (``commands_without_recorded_state``) and
    left out; a command without a stamp gives none.

Command latency (``command_latency_ms_*``, not here)
    The planner's own measure, from its last status: state received -> command published,
    over every command of the run (:data:`i2c_ros.wire.names.COMMAND_LATENCY_MS_P50`,
    :meth:`~i2c_ros.analysis.diagnostics.DiagnosticsTrack.command_latency`). The policy's
    latency is in :mod:`~i2c_ros.analysis.policy_track`.
"""
from __future__ import annotations

from collections import OrderedDict
from typing import Any

import numpy as np

from i2c_ros.analysis.stats import Reservoir, RunningStats
from i2c_ros.analysis.track import Command, State, Track
from i2c_ros.wire import names

STATES_KEPT = 4096
"""How many recent states' log times are kept to match commands to."""


class LatencyTrack(Track):
    """The round trip (module docstring)."""

    def __init__(self, reservoir_size: int = 100_000) -> None:
        self._state_log: OrderedDict[int, int] = OrderedDict()
        self._trip = Reservoir(reservoir_size)
        self._stats = RunningStats()
        self._unmatched = 0

    def on_state(self, s: State) -> None:
        """Remember when the state with this stamp was logged."""
        self._state_log[s.stamp_ns] = s.log_ns
        if len(self._state_log) > STATES_KEPT:
            self._state_log.popitem(last=False)

    def on_command(self, c: Command) -> None:
        """Match a stamped command to its state."""
        if c.stamp_ns <= 0:
            return
        state_log = self._state_log.get(c.stamp_ns)
        if state_log is None:
            self._unmatched += 1
        else:
            trip = (c.log_ns - state_log) / 1e6
            self._trip.add(trip)
            self._stats.add(trip)

    def summary(self) -> dict[str, Any]:
        """The summary's round-trip keys (module docstring)."""
        return {names.ROUND_TRIP_MS_P50: self._trip.percentile(50),
                names.ROUND_TRIP_MS_P99: self._trip.percentile(99),
                'round_trip_ms_mean': self._stats.scalar('mean'),
                'round_trip_ms_max': self._stats.scalar('max'),
                'commands_without_recorded_state': self._unmatched}

    def sample(self) -> np.ndarray:
        """The kept round trips (ms), for the latency plot."""
        return self._trip.values()


__all__ = ['STATES_KEPT', 'LatencyTrack']
