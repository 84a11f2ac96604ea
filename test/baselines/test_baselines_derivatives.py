"""Finite-difference Jacobians and the Gauss-Newton quadratisation."""
import numpy as np
import pytest

from i2c_ros import tasks
from i2c_ros.baselines.derivatives import dynamics_jacobians, quadratize_cost


def test_linear_jacobians_exact():
    A = np.array([[1.0, 0.2], [-0.3, 0.9]])
    B = np.array([[0.5], [1.0]])
    task = tasks.linear_quadratic(A, B, np.eye(2), 1.0, np.eye(2), 4, [1.0, 2.0])
    xs = np.random.default_rng(0).standard_normal((5, 2))
    us = np.random.default_rng(1).standard_normal((4, 1))
    Aj, Bj = dynamics_jacobians(task, xs, us)
    np.testing.assert_allclose(Aj, np.repeat(A[None], 4, 0), atol=1e-9)
    np.testing.assert_allclose(Bj, np.repeat(B[None], 4, 0), atol=1e-9)


def test_pendulum_input_jacobian_at_and_beyond_the_limit():
    task = tasks.pendulum(horizon=3)
    dt = task.dt
    xs = np.zeros((3, 2))
    us = np.array([[0.5], [2.0], [3.0]])  # inside, at the limit, beyond it
    _, Bj = dynamics_jacobians(task, xs, us)
    full = np.array([dt * dt * 3.0, dt * 3.0])
    np.testing.assert_allclose(Bj[0, :, 0], full, rtol=1e-7)
    np.testing.assert_allclose(Bj[1, :, 0], full, rtol=1e-7)  # inward, not half
    np.testing.assert_allclose(Bj[2, :, 0], 0.0, atol=1e-12)


def test_gauss_newton_quadratisation_of_pendulum_cost():
    task = tasks.pendulum(horizon=2)
    xs = np.array([[0.3, -0.2], [0.5, 1.0], [1.0, 0.1]])
    us = np.array([[0.4], [-1.0]])
    cq = quadratize_cost(task, xs, us)
    assert cq.cost == pytest.approx(task.cost(xs, us))
    th, thd = xs[0]
    Jphi = np.array([[np.cos(th), 0.0], [-np.sin(th), 0.0], [0.0, 1.0]])
    e = np.array([np.sin(th), np.cos(th) - 1.0, thd])
    np.testing.assert_allclose(cq.lx[0], 2 * Jphi.T @ task.Q @ e, rtol=1e-7)
    np.testing.assert_allclose(cq.lxx[0], 2 * Jphi.T @ task.Q @ Jphi, rtol=1e-7)
    np.testing.assert_allclose(cq.luu[0], 2 * task.R)
    np.testing.assert_allclose(cq.lu[0], 2 * task.R @ us[0])
    # gradient agrees with a finite difference of the true cost
    h = 1e-6
    dx = np.zeros_like(xs)
    dx[0, 0] = h
    num = (task.cost(xs + dx, us) - task.cost(xs - dx, us)) / (2 * h)
    assert cq.lx[0, 0] == pytest.approx(num, rel=1e-6)
