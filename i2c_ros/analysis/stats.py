"""Streaming statistics with bounded memory, for the one-pass bag analysis.

:class:`RunningStats` (Welford mean, deviation and range of a vector stream),
:class:`Reservoir` (a uniform sample of fixed size, for percentiles), :class:`Decimator`
(at most ``max_points`` evenly spaced samples of a stream of unknown length: the stride
doubles when full) and :class:`TopicStats` (count and span of one topic).
"""
from __future__ import annotations

import random
from dataclasses import dataclass
from typing import Any

import numpy as np


class RunningStats:
    """Count, mean, standard deviation, minimum and maximum of a vector stream (Welford)."""

    def __init__(self) -> None:
        self.n = 0
        self.mean: np.ndarray | None = None
        self._m2: np.ndarray | None = None
        self.min: np.ndarray | None = None
        self.max: np.ndarray | None = None

    def add(self, value: np.ndarray | float) -> None:
        """Add one sample (a scalar or a vector of fixed size)."""
        v = np.atleast_1d(np.asarray(value, dtype=float))
        if self.mean is not None and self.mean.shape != v.shape:
            raise ValueError(f'sample of shape {v.shape} in a stream of shape {self.mean.shape}')
        if self.mean is None or self._m2 is None or self.min is None or self.max is None:
            self.mean, self._m2 = np.zeros_like(v), np.zeros_like(v)
            self.min, self.max = v.copy(), v.copy()
        self.n += 1
        delta = v - self.mean
        self.mean = self.mean + delta / self.n
        self._m2 = self._m2 + delta * (v - self.mean)
        self.min = np.minimum(self.min, v)
        self.max = np.maximum(self.max, v)

    @property
    def std(self) -> np.ndarray | None:
        """Return the population standard deviation (``None`` before the first sample)."""
        if self._m2 is None or self.n == 0:
            return None
        return np.sqrt(self._m2 / self.n)

    def summary(self) -> dict[str, Any]:
        """Return ``{count, mean, std, min, max}`` as lists (``None`` when empty)."""
        def out(a: np.ndarray | None) -> list[float] | None:
            return None if a is None else [float(x) for x in a]

        return {'count': self.n, 'mean': out(self.mean), 'std': out(self.std),
                'min': out(self.min), 'max': out(self.max)}

    def scalar(self, what: str) -> float | None:
        """Return one statistic of a scalar stream (``mean``, ``std``, ``min``, ``max``)."""
        a = self.std if what == 'std' else getattr(self, what)
        return None if a is None else float(a[0])


class Reservoir:
    """A uniform random sample of fixed size of a scalar stream (exact while it fits)."""

    def __init__(self, size: int = 100_000, seed: int = 0) -> None:
        self.size = size
        self.seen = 0
        self._items: list[float] = []
        self._rng = random.Random(seed)

    def add(self, value: float) -> None:
        """Offer one value (Algorithm R)."""
        self.seen += 1
        if len(self._items) < self.size:
            self._items.append(value)
        else:
            j = self._rng.randrange(self.seen)
            if j < self.size:
                self._items[j] = value

    def values(self) -> np.ndarray:
        """Return the kept values."""
        return np.asarray(self._items, dtype=float)

    def percentile(self, q: float) -> float | None:
        """Return the ``q``-th percentile (numpy's linear rule) or ``None`` when empty."""
        if not self._items:
            return None
        return float(np.percentile(self.values(), q))


class Decimator:
    """Keep at most ``max_points`` evenly spaced samples of a stream of unknown length.

    Call :meth:`offer` once per sample; keep the sample (with :meth:`keep`) only when it
    returns ``True``. When full, every other kept sample is dropped and the stride doubles.
    """

    def __init__(self, max_points: int) -> None:
        self.max_points = max(2, int(max_points))
        self.stride = 1
        self.seen = 0
        self.items: list[Any] = []

    def offer(self) -> bool:
        """Count one sample; tell whether it should be kept."""
        keep = self.seen % self.stride == 0
        self.seen += 1
        return keep

    def keep(self, item: Any) -> None:
        """Store a sample that :meth:`offer` accepted."""
        self.items.append(item)
        if len(self.items) > self.max_points:
            self.items = self.items[::2]
            self.stride *= 2


@dataclass
class TopicStats:
    """Count and log-time span of one topic."""

    name: str
    schema_name: str
    count: int = 0
    first_ns: int | None = None
    last_ns: int | None = None

    def add(self, log_time: int) -> None:
        """Count one message."""
        self.count += 1
        if self.first_ns is None or log_time < self.first_ns:
            self.first_ns = log_time
        if self.last_ns is None or log_time > self.last_ns:
            self.last_ns = log_time

    @property
    def rate_hz(self) -> float | None:
        """Return the mean rate ``(count - 1) / span`` (``None`` for fewer than 2 messages)."""
        if self.count < 2 or self.first_ns is None or self.last_ns is None:
            return None
        span = (self.last_ns - self.first_ns) / 1e9
        return (self.count - 1) / span if span > 0 else None



__all__ = ['Decimator', 'Reservoir', 'RunningStats', 'TopicStats']
