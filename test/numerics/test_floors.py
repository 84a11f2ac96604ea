"""The diagonal floors that repair a covariance rounding left singular (numerics.linalg)."""
import numpy as np
import pytest

from i2c_ros.numerics.linalg import (
    FLOOR_ATTEMPTS,
    FLOOR_LEVELS,
    add_floor,
    cholesky,
    floor_for,
    floored_cholesky,
    inverse_condition,
)


def _spd(n: int, smallest: float, seed: int = 0) -> np.ndarray:
    """A random SPD matrix with eigenvalues from 1 down to ``smallest``."""
    rng = np.random.default_rng(seed)
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    lam = np.logspace(0.0, np.log10(smallest), n)
    return (Q * lam) @ Q.T


def test_a_matrix_that_factors_is_left_as_it_is() -> None:
    a = _spd(6, 1e-8)
    before = a.copy()
    low, ref = np.empty_like(a), np.empty_like(a)
    assert floored_cholesky(a, low, 1e-13, np.empty(12))
    assert cholesky(before, ref)
    np.testing.assert_array_equal(a, before)
    np.testing.assert_array_equal(low, ref)


def test_a_singular_covariance_gets_the_smallest_floor_that_factors() -> None:
    v = np.array([1.0, 2.0, -1.0, 0.5])
    a = np.outer(v, v) + np.diag([0.0, 1.0, 1.0, 1.0])
    a[:, 0] = a[0, :] = 0.0  # a direction the model made deterministic: zero variance
    low = np.empty_like(a)
    assert not cholesky(a.copy(), low)
    repaired = a.copy()
    assert floored_cholesky(repaired, low)
    floor = np.diag(repaired - a)
    mean = np.trace(np.abs(a)) / 4
    np.testing.assert_allclose(floor, FLOOR_LEVELS[0] * (np.abs(np.diag(a)) + mean), rtol=1e-3)
    np.testing.assert_array_equal(repaired - np.diag(np.diag(repaired)),
                                  a - np.diag(np.diag(a)))
    np.testing.assert_allclose(low @ low.T, repaired, atol=1e-14)


def test_an_ill_conditioned_prediction_gets_a_floor_when_asked() -> None:
    a = _spd(5, 1e-16, seed=1)
    low = np.empty_like(a)
    kept = a.copy()
    assert floored_cholesky(kept, low)  # without a ratio: it factors, so it stays
    np.testing.assert_array_equal(kept, a)
    assert floored_cholesky(a, low, 1e-13, np.empty(10))
    assert np.linalg.cond(a) < 1e13
    assert np.abs(a - kept).max() < 1e-10


@pytest.mark.parametrize('seed', range(5))
def test_inverse_condition_finds_a_lost_direction(seed: int) -> None:
    """Within a factor 10 of the correlation matrix's, whatever the coordinates' units."""
    scale = np.diag(10.0 ** np.random.default_rng(seed).uniform(-3, 3, 8))
    for smallest in (1e-3, 1e-9, 1e-15):
        a = scale @ _spd(8, smallest, seed=seed) @ scale
        low = np.empty_like(a)
        assert cholesky(a, low)
        estimate = inverse_condition(a, low, np.empty(16))
        d = np.sqrt(np.diag(a))
        exact = 1.0 / np.linalg.cond(a / np.outer(d, d))
        assert exact / 10 < estimate < 10 * exact


def test_floors_run_out() -> None:
    a = -np.eye(3)  # far from positive: no floor of at most 1e-6 helps
    assert not floored_cholesky(a, np.empty_like(a))
    assert not add_floor(np.zeros((2, 2)), 1e-12)
    b = np.eye(2)
    assert floor_for(b, 0) and np.array_equal(b, np.eye(2))
    assert not floor_for(b, FLOOR_ATTEMPTS)


@pytest.mark.parametrize('level', FLOOR_LEVELS)
def test_add_floor_scales_with_each_variance_and_the_mean(level: float) -> None:
    a = np.diag([4.0, 0.0, 1e-6])
    assert add_floor(a, level)
    mean = (4.0 + 1e-6) / 3
    np.testing.assert_allclose(np.diag(a), [4.0 + level * (4.0 + mean), level * mean,
                                            1e-6 + level * (1e-6 + mean)])
