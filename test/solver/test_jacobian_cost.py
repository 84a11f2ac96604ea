"""The cost cell of an exact linearisation equals the moment form and the Kalman update.

``sequential_cost_update`` (the rows of the linearised observation one at a time) against
``cells.cost_update`` on ``(J S J', S J')`` and against the closed-form update in numpy;
``expected_cost_rows`` against ``cells.expected_quadratic_of`` on the same moments.
"""
import numpy as np
import pytest

from i2c_ros.inference.linearize import jacobian_moments
from i2c_ros.solver import cells
from i2c_ros.solver.jacobian_cost import expected_cost_rows, row_pattern, sequential_cost_update


def _problem(rng, n=7, nz=9):
    L = rng.standard_normal((n, n))
    S = L @ L.T + 0.3 * np.eye(n)
    J = np.zeros((nz, n))
    J[np.arange(n), np.arange(n)] = 1.0          # features that are coordinates
    J[n:, :3] = rng.standard_normal((nz - n, 3))  # and a nonlinear map of a few
    J[2, 2] = 0.0                                 # a coordinate the cost ignores
    return S, rng.standard_normal(n), J, rng.standard_normal(nz), rng.standard_normal(nz)


def _pattern(J):
    counts = np.empty(J.shape[0], np.int64)
    cols = np.empty(J.shape, np.int64)
    row_pattern(J, counts, cols)
    return counts, cols


def _sequential(S, m, J, mz, zstar, Fa):
    n = m.shape[0]
    sel = np.empty(Fa.shape[1], np.int64)
    cells.selection(Fa, sel)
    out = (np.empty(n), np.empty((n, n)))
    ok = sequential_cost_update(m, S, mz, J, *_pattern(J), zstar, Fa, sel, *out,
                                np.empty(n, np.int64), cells.workspace(n, J.shape[0], 1))
    return ok, out, sel


@pytest.mark.parametrize('dense', [False, True])
def test_sequential_update_equals_the_moment_form_and_the_kalman_update(dense):
    rng = np.random.default_rng(4)
    S, m, J, mz, zstar = _problem(rng)
    n, nz = J.shape[1], J.shape[0]
    w = rng.uniform(0.1, 5.0, nz)
    w[-1] = 1e4                                   # a stiff target, as the UR5's tool
    Fa = np.diag(np.sqrt(w))
    if dense:
        Q, _ = np.linalg.qr(rng.standard_normal((nz, nz)))
        Fa = Fa @ Q                               # the same weight, not a selection
    ok, (m1, S1), sel = _sequential(S, m, J, mz, zstar, Fa)
    assert ok
    assert (sel >= 0).all() != dense
    np.testing.assert_array_equal(S1, S1.T)
    Sz, Csz = np.empty((nz, nz)), np.empty((n, nz))
    jacobian_moments(S, J, Sz, Csz, np.empty(n, np.int64))
    m2, S2 = np.empty(n), np.empty((n, n))
    assert cells.cost_update(m, S, mz, Sz, Csz, zstar, Fa, sel, m2, S2,
                             cells.workspace(n, nz, nz))
    np.testing.assert_allclose(m1, m2, rtol=1e-11, atol=1e-12)
    np.testing.assert_allclose(S1, S2, rtol=1e-10, atol=1e-12)
    H = Fa.T @ J
    G = S @ H.T @ np.linalg.inv(np.eye(nz) + H @ S @ H.T)
    np.testing.assert_allclose(m1, m + G @ (Fa.T @ (zstar - mz)), rtol=1e-10, atol=1e-11)
    np.testing.assert_allclose(S1, S - G @ H @ S, rtol=1e-9, atol=1e-11)
    assert not np.allclose(S1, S, atol=1e-3)


def test_sequential_update_refuses_a_covariance_that_is_not_positive():
    rng = np.random.default_rng(5)
    _, m, J, mz, zstar = _problem(rng)
    Fa = 2.0 * np.eye(J.shape[0])
    ok, _, _ = _sequential(-np.eye(m.shape[0]), m, J, mz, zstar, Fa)
    assert not ok


@pytest.mark.parametrize('diagonal', [True, False])
def test_expected_cost_rows_equals_the_moment_form(diagonal):
    rng = np.random.default_rng(6)
    S, m, J, mz, zstar = _problem(rng)
    n, nz = J.shape[1], J.shape[0]
    if diagonal:
        W = np.diag(rng.uniform(0.0, 3.0, nz))
        W[4, 4] = 0.0
    else:
        A = rng.standard_normal((nz, nz))
        W = A @ A.T
    Sz, Csz = np.empty((nz, nz)), np.empty((n, nz))
    jacobian_moments(S, J, Sz, Csz, np.empty(n, np.int64))
    got = expected_cost_rows(mz, J, *_pattern(J), S, W, zstar)
    e = mz - zstar
    assert got == pytest.approx(np.trace(W @ (np.outer(e, e) + J @ S @ J.T)), rel=1e-12)
    assert got == pytest.approx(cells.expected_quadratic_of(mz, Sz, W, zstar), rel=1e-13)


def test_row_pattern_lists_each_rows_nonzeros_in_order():
    J = np.array([[0.0, 2.0, 0.0, -1.0], [0.0, 0.0, 0.0, 0.0], [3.0, 0.0, 0.0, 0.0]])
    counts, cols = _pattern(J)
    assert counts.tolist() == [2, 0, 1]
    assert cols[0, :2].tolist() == [1, 3] and cols[2, 0] == 0
