"""The planner's whole-run latency percentiles (:class:`i2c_ros.ros.latency.LatencyHistogram`)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from i2c_ros.ros.latency import BINS_PER_DECADE, LatencyHistogram

WIDTH = 10 ** (1 / BINS_PER_DECADE) - 1


@pytest.mark.parametrize('seed', [0, 1])
def test_percentiles_within_one_bin_of_numpy_over_the_whole_run(seed):
    rng = np.random.default_rng(seed)
    samples = np.concatenate([rng.lognormal(0.0, 0.4, 200_000),
                              rng.uniform(5.0, 80.0, 500)])  # a tail late in the run
    h = LatencyHistogram()
    for v in samples:
        h.add(float(v))
    assert h.count == samples.size
    assert h.mean == pytest.approx(samples.mean(), rel=1e-9)
    assert (h.min, h.max) == (samples.min(), samples.max())
    for q in (1, 50, 90, 99, 99.9):
        assert h.percentile(q) == pytest.approx(np.percentile(samples, q), rel=WIDTH), q
    assert h.percentile(100) == samples.max() and h.percentile(0) == samples.min()


def test_empty_tiny_huge_and_non_finite_samples():
    h = LatencyHistogram()
    assert math.isnan(h.percentile(50)) and math.isnan(h.mean)
    for v in (1e-9, float('nan'), float('inf'), 1e9, 2.0):
        h.add(v)
    assert h.count == 3 and h.min == 1e-9 and h.max == 1e9
    assert h.percentile(50) == pytest.approx(2.0, rel=WIDTH)
