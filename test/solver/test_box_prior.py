"""The NUV box prior on the inputs (i2c_ros.solver.box_prior)."""
import numpy as np
import pytest

from i2c_ros.solver.box_prior import box_factor, box_update, box_weights


def _factor(m, V, lo=-1.0, hi=1.0, weight=2.0, alpha=1.5):
    ms = np.array([[0.0, m]])
    Ss = np.array([[[1.0, 0.0], [0.0, V]]])
    mean, var = np.empty((1, 1)), np.empty((1, 1))
    box_factor(ms, Ss, 1, np.array([lo]), np.array([hi]), np.array([weight]), alpha,
               mean, var)
    return mean[0, 0], var[0, 0]


def test_box_factor_is_the_closed_form_em_update():
    gamma = 1.5 * 2.0
    for m, V in ((0.3, 0.0), (0.3, 0.2), (2.5, 0.1), (-4.0, 0.0)):
        sa = np.sqrt(V + (m + 1.0) ** 2) / gamma
        sb = np.sqrt(V + (m - 1.0) ** 2) / gamma
        mean, var = _factor(m, V)
        assert var == pytest.approx(1.0 / (1.0 / sa + 1.0 / sb))
        assert mean == pytest.approx(var * (-1.0 / sa + 1.0 / sb))
    # inside the box (no variance) the factor holds the input where it is
    assert _factor(0.3, 0.0)[0] == pytest.approx(0.3)
    # beyond a bound it pulls the input back inside
    assert -1.0 < _factor(2.5, 0.0)[0] < 1.0
    assert -1.0 < _factor(-4.0, 0.0)[0] < 1.0


def test_unbounded_inputs_get_no_factor():
    w = box_weights(np.array([-1.0, -np.inf]), np.array([3.0, np.inf]), 100.0)
    assert w[0] == pytest.approx(100.0 / 16.0) and w[1] == 0.0
    mean, var = np.empty((1, 2)), np.empty((1, 2))
    box_factor(np.zeros((1, 3)), np.eye(3)[None], 1, np.array([-1.0, -np.inf]),
               np.array([3.0, np.inf]), w, 1.0, mean, var)
    assert np.isfinite(var[0, 0]) and var[0, 1] == np.inf


def test_box_update_is_the_kalman_update_on_each_input():
    rng = np.random.default_rng(0)
    n, nx = 5, 3
    M = rng.standard_normal((n, n))
    S = M @ M.T + np.eye(n)
    m = rng.standard_normal(n)
    mean, var = np.array([0.4, -0.2]), np.array([0.3, np.inf])
    m_ref, S_ref = m.copy(), S.copy()
    h = np.zeros(n)
    h[nx] = 1.0
    g = S_ref @ h / (h @ S_ref @ h + var[0])
    m_ref = m_ref + g * (mean[0] - h @ m_ref)
    S_ref = S_ref - np.outer(g, h @ S_ref)
    box_update(m, S, nx, mean, var, np.empty(n))
    np.testing.assert_allclose(m, m_ref, atol=1e-12)
    np.testing.assert_allclose(S, S_ref, atol=1e-12)
