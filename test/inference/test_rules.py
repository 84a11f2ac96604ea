"""Inference rules: exact agreement on linear maps, cubature against Monte Carlo."""
import numpy as np
import pytest

from i2c_ros import I2C, tasks
from i2c_ros.inference.rules import RULES, make_points, moments, n_points

PRM = np.array([1.0, 2.0, 1.0, 1e-6])


def _moments(rule, m, S, h):
    n = m.size
    npt = n_points(rule, n)
    pts, wm, wc = np.empty((npt, n)), np.empty(npt), np.empty(npt)
    assert make_points(rule, m, S, PRM, pts, wm, wc)
    Y = np.ascontiguousarray(h(pts))
    ny = Y.shape[1]
    my, Syy, Csy = np.empty(ny), np.empty((ny, ny)), np.empty((n, ny))
    moments(rule, m, S, pts, Y, wm, wc, my, Syy, Csy)
    return my, Syy, Csy


@pytest.fixture
def gaussian():
    rng = np.random.default_rng(3)
    L = rng.standard_normal((4, 4))
    return rng.standard_normal(4), L @ L.T + 0.5 * np.eye(4)


def test_rules_are_exact_on_linear_maps(gaussian):
    m, S = gaussian
    M = np.arange(12.0).reshape(3, 4) / 7.0
    c = np.array([1.0, -2.0, 0.5])
    exact = (M @ m + c, M @ S @ M.T, S @ M.T)
    for rule in RULES.values():
        got = _moments(rule, m, S, lambda x: x @ M.T + c)
        for a, b in zip(got, exact):
            np.testing.assert_allclose(a, b, rtol=1e-7, atol=1e-8)


def test_cubature_matches_monte_carlo_on_a_nonlinear_map():
    m = np.array([0.3, -0.2])
    S = np.array([[0.01, 0.002], [0.002, 0.015]])

    def h(x):
        return np.stack([np.sin(x[:, 0]) * x[:, 1], np.cos(x[:, 0] + x[:, 1]),
                         x[:, 0] ** 2], axis=1)

    my, Syy, Csy = _moments(RULES['cubature'], m, S, h)
    rng = np.random.default_rng(0)
    X = rng.multivariate_normal(m, S, size=400_000)
    Y = h(X)
    mc_mean = Y.mean(0)
    mc_cov = np.cov(Y.T)
    mc_cross = (X - X.mean(0)).T @ (Y - mc_mean) / (len(X) - 1)
    np.testing.assert_allclose(my, mc_mean, atol=5e-4)
    np.testing.assert_allclose(Syy, mc_cov, atol=5e-4)
    np.testing.assert_allclose(Csy, mc_cross, atol=5e-4)
    lin = _moments(RULES['linearize'], m, S, h)
    assert abs(lin[0][2] - mc_mean[2]) > 5e-3


def test_rules_give_the_same_solution_on_linear_dynamics(lq_system):
    A, B, Q, R, Qf = lq_system
    task = tasks.linear_quadratic(A, B, Q, R, Qf, horizon=15, x0=[1.0, 2.0, -1.0],
                                  process_noise=1e-3 * np.eye(3), input_prior_cov=4.0)
    sols = [I2C(task, inference=r, mode='feedback', certainty_equivalent=False,
                alpha=1.0, alpha_adaptive=False).solve(iterations=3) for r in RULES]
    for other in sols[1:]:
        np.testing.assert_allclose(other.joint_mean, sols[0].joint_mean, rtol=1e-6,
                                   atol=1e-8)
        np.testing.assert_allclose(other.joint_cov, sols[0].joint_cov, rtol=1e-6, atol=1e-9)
