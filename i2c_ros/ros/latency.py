"""Percentiles of a latency over a whole run in constant memory and time (ROS-free).

:class:`LatencyHistogram` counts samples in logarithmic bins, ``BINS_PER_DECADE`` per
decade from ``LOW_MS`` to ``HIGH_MS`` (below and above: the end bins), and keeps the exact
count, mean, minimum and maximum. A percentile is interpolated inside its bin, so it is
within one bin width (``10 ** (1 / BINS_PER_DECADE) - 1``, 1.2 %) of the exact sample
percentile; adding a sample costs one logarithm, and a percentile one pass over the bins.
The planner uses it for its command latency (state received -> command published) over
every command of a run, not a window of the last ones.
"""
from __future__ import annotations

import math

LOW_MS = 1e-3
HIGH_MS = 1e5
BINS_PER_DECADE = 200
_log10 = math.log10


class LatencyHistogram:
    """Samples in ms: :meth:`add`, then :meth:`percentile`, :attr:`count`, :attr:`mean`."""

    def __init__(self) -> None:
        self._log_low = math.log10(LOW_MS)
        self._n_bins = int(round((math.log10(HIGH_MS) - self._log_low) * BINS_PER_DECADE))
        self._bins = [0] * self._n_bins
        self.count = 0
        self._sum = 0.0
        self.min = math.inf
        self.max = -math.inf

    def add(self, ms: float) -> None:
        """Count one sample (a non-finite one is ignored). About 0.3 us: on the command path."""
        if not -math.inf < ms < math.inf:
            return
        i = int((_log10(ms) - self._log_low) * BINS_PER_DECADE) if ms > LOW_MS else 0
        self._bins[i if i < self._n_bins else -1] += 1
        self.count += 1
        self._sum += ms
        if ms < self.min:
            self.min = ms
        if ms > self.max:
            self.max = ms

    @property
    def mean(self) -> float:
        """The mean of the samples (NaN when there are none)."""
        return self._sum / self.count if self.count else math.nan

    def _edge(self, i: float) -> float:
        return 10.0 ** (self._log_low + i / BINS_PER_DECADE)

    def percentile(self, q: float) -> float:
        """The ``q``-th percentile (0-100; NaN when empty), clipped to [min, max]."""
        if not self.count:
            return math.nan
        if q <= 0 or q >= 100:
            return self.min if q <= 0 else self.max
        rank = q / 100.0 * (self.count - 1)
        seen = 0
        for i, n in enumerate(self._bins):
            if n and seen + n > rank:
                value = self._edge(i + (rank - seen + 0.5) / n)
                return min(max(value, self.min), self.max)
            seen += n
        return self.max


__all__ = ['BINS_PER_DECADE', 'HIGH_MS', 'LOW_MS', 'LatencyHistogram']
