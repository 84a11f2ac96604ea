"""The command covariance of a run: the mean command sigma and a decimated series.

``command_sigma_mean``: per input, the mean over the run of the square root of the
covariance's diagonal (negative variances count as zero).
"""
from __future__ import annotations

from typing import Any

import numpy as np

from i2c_ros.analysis.result import Series
from i2c_ros.analysis.stats import Decimator, RunningStats
from i2c_ros.analysis.track import Track


class CovarianceTrack(Track):
    """The command sigmas (module docstring)."""

    def __init__(self, max_points: int = 4000) -> None:
        self.stats = RunningStats()
        self._series = Decimator(max_points)

    def on_covariance(self, t: float, cov: np.ndarray) -> None:
        """Take one covariance matrix logged ``t`` s into the bag."""
        sigma = np.sqrt(np.clip(np.diag(cov), 0.0, None))
        self.stats.add(sigma)
        if self._series.offer():
            self._series.keep((t, sigma))

    def summary(self) -> dict[str, Any]:
        """The summary's sigma key."""
        return {'command_sigma_mean': self.stats.summary()['mean']}

    def fill(self, series: Series) -> None:
        """Put the decimated sigmas into ``series`` (when every one has the same size)."""
        items = self._series.items
        if items and all(len(v) == len(items[0][1]) for _, v in items):
            series.sigma_t = np.array([t for t, _ in items])
            series.sigmas = np.stack([v for _, v in items])


__all__ = ['CovarianceTrack']
