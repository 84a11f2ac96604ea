"""The states of a run: their count and spacing, those before the first command, a series.

Summary keys: ``state_count`` (states read), ``state_period_ms_p50`` (the median stamp
spacing of consecutive states, in ms), ``states_before_first_command`` and
``repeated_state_stamps`` (states whose stamp does not follow the previous one's: a
repeated or out-of-order stamp). The decimated series (log seconds, with each state's
plant time) is for the plots and the animation.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from i2c_ros.analysis.result import Series
from i2c_ros.analysis.stats import Decimator, Reservoir
from i2c_ros.analysis.track import Command, State, Track


class StateTrack(Track):
    """Counts, spacing and the decimated series of the states (module docstring)."""

    def __init__(self, max_points: int = 4000, reservoir_size: int = 100_000) -> None:
        self.count = 0
        self._before_command = 0
        self._commanded = False
        self._last_stamp: int | None = None
        self._repeats = 0
        self._period = Reservoir(reservoir_size)
        self._series = Decimator(max_points)

    def on_command(self, c: Command) -> None:
        """A command was read: later states are no longer before the first command."""
        self._commanded = True

    def on_state(self, s: State) -> None:
        """Count the state, its spacing from the previous one, and keep it for the series."""
        if self._last_stamp is not None:
            gap = (s.stamp_ns - self._last_stamp) / 1e9
            if gap <= 0:
                self._repeats += 1
            else:
                self._period.add(gap * 1e3)
        self._last_stamp = s.stamp_ns
        if not self._commanded:
            self._before_command += 1
        self.count += 1
        if self._series.offer():
            self._series.keep((s.t, s.x, s.t_plant))

    def summary(self) -> dict[str, Any]:
        """The summary's state keys (module docstring)."""
        return {'state_count': self.count,
                'state_period_ms_p50': self._period.percentile(50),
                'states_before_first_command': self._before_command,
                'repeated_state_stamps': self._repeats}

    def fill(self, series: Series) -> None:
        """Put the decimated states into ``series``."""
        if self._series.items:
            series.state_t = np.array([t for t, _, _ in self._series.items])
            series.states = np.stack([x for _, x, _ in self._series.items])
            series.state_t_plant = np.array([t for _, _, t in self._series.items])


__all__ = ['StateTrack']
