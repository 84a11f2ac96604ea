"""The commands of a run: statistics, the share at an input limit, a decimated series.

Summary keys: ``command_count``, per input ``command_mean``, ``command_std`` (population),
``command_min`` and ``command_max``, and ``saturation_fraction``: the share of command
components ``u_i`` with ``u_i >= u_max,i - SATURATION_TOL`` or
``u_i <= u_min,i + SATURATION_TOL`` (finite limits only). Commands are taken as recorded.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from i2c_ros.analysis.result import Series
from i2c_ros.analysis.stats import Decimator, RunningStats
from i2c_ros.analysis.track import Command, Track

SATURATION_TOL = 1e-9


class CommandTrack(Track):
    """Statistics and series of the commands (module docstring)."""

    def __init__(self, max_points: int = 4000) -> None:
        self.stats = RunningStats()
        self._saturated = 0
        self._components = 0
        self._series = Decimator(max_points)

    def on_command(self, c: Command) -> None:
        """Take one command."""
        self.stats.add(c.u)
        for i, v in enumerate(c.u):
            self._components += 1
            hi, lo = c.task.u_max[i], c.task.u_min[i]
            if (math.isfinite(hi) and v >= hi - SATURATION_TOL) or (
                    math.isfinite(lo) and v <= lo + SATURATION_TOL):
                self._saturated += 1
        if self._series.offer():
            self._series.keep((c.t, c.u))

    def summary(self) -> dict[str, Any]:
        """The summary's command keys (module docstring)."""
        s = self.stats.summary()
        return {'command_count': self.stats.n, 'command_mean': s['mean'],
                'command_std': s['std'], 'command_min': s['min'], 'command_max': s['max'],
                'saturation_fraction': self._saturated / self._components
                if self._components else None}

    def fill(self, series: Series) -> None:
        """Put the decimated commands into ``series``."""
        if self._series.items:
            series.command_t = np.array([t for t, _ in self._series.items])
            series.commands = np.stack([u for _, u in self._series.items])


__all__ = ['SATURATION_TOL', 'CommandTrack']
