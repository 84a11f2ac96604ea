"""The input bounds inside the inference (docs/method.md, "Input bounds").

A task whose unconstrained optimum saturates (a double integrator pushed from rest, the
optimum's first inputs about 1.9 times the bound): with every rule but ``clip`` the
posterior input means, the feed-forward and the executed commands stay in the box, and
a clamped input has no feedback.
"""
import numpy as np
import pytest

from i2c_ros import tasks
from i2c_ros.solver.box_prior import NUV_TOLERANCE
from i2c_ros.solver.clamp import TOLERANCE, clamp_policy, clamped_inputs
from i2c_ros.solver.i2c import I2C
from i2c_ros.solver.policy import Policy

LIMIT = 1.0


def _task(limit=LIMIT):
    A = np.array([[1.0, 0.1], [0.0, 1.0]])
    B = np.array([[0.005], [0.1]])
    return tasks.linear_quadratic(A, B, np.diag([10.0, 1.0]), np.array([[0.01]]),
                                  np.diag([100.0, 10.0]), 8, np.array([2.0, 0.0]),
                                  u_min=-limit, u_max=limit, input_prior_cov=4.0)


def _solve(bounds, compiled=True):
    return I2C(_task(), inference='cubature', mode='feedback', alpha=1.0,
               alpha_adaptive=False, input_bounds=bounds, compiled=compiled).solve(40)


def test_clip_alone_leaves_the_posterior_outside_the_box():
    sol = _solve('clip')
    assert np.abs(sol.input_mean).max() > 1.5 * LIMIT
    assert np.abs(sol.policy.mu).max() > 1.5 * LIMIT


@pytest.mark.parametrize('bounds', ['clamp', 'nuv', 'squash'])
def test_feedforward_and_executed_inputs_respect_the_bounds(bounds):
    sol = _solve(bounds)
    policy = sol.policy
    tol = 1e-9
    assert np.all(np.abs(policy.mu) <= LIMIT + tol)
    feedforward = policy.k + np.einsum('tij,tj->ti', policy.K, policy.mx)
    assert np.all(np.abs(feedforward) <= LIMIT + tol)
    tolerance = NUV_TOLERANCE if bounds == 'nuv' else TOLERANCE
    clamped = clamped_inputs(policy.mu, np.array([-LIMIT]), np.array([LIMIT]), tolerance)
    assert clamped.any()  # the optimum saturates
    assert np.all(policy.K[clamped] == 0.0)
    rng = np.random.default_rng(0)
    for t in range(policy.horizon):
        for x in policy.mx[t] + 0.3 * rng.standard_normal((20, 2)):
            assert abs(policy.act(t, x).u[0]) <= LIMIT


@pytest.mark.parametrize('bounds', ['nuv', 'squash'])
def test_the_posterior_input_means_respect_the_bounds(bounds):
    sol = _solve(bounds)
    assert np.abs(sol.input_mean).max() <= LIMIT * (1 + 1e-3)
    assert np.abs(sol.input_mean).max() >= 0.99 * LIMIT  # and use them


@pytest.mark.parametrize('bounds', ['nuv', 'squash'])
def test_compiled_and_numpy_paths_agree_under_bounds(bounds):
    a, b = _solve(bounds), _solve(bounds, compiled=False)
    np.testing.assert_allclose(a.joint_mean, b.joint_mean, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(a.policy.K, b.policy.K, rtol=1e-8, atol=1e-9)


def test_clamp_policy_zeroes_the_gain_rows_of_inputs_on_a_bound():
    H, nx, nu = 3, 2, 2
    K = np.arange(H * nu * nx, dtype=float).reshape(H, nu, nx) + 1.0
    mx = np.ones((H, nx))
    mu = np.array([[0.5, 3.0], [-2.0, 0.0], [1.0, -1.0]])
    k = mu - np.einsum('tij,tj->ti', K, mx)
    eye = np.broadcast_to(np.eye(nu), (H, nu, nu)).copy()
    policy = Policy(K=K, k=k, Sigma=eye, mx=mx, Sx=np.broadcast_to(np.eye(nx), (H, nx, nx)),
                    mu=mu, Su=eye, u_min=np.array([-1.0, -1.0]), u_max=np.array([1.0, 1.0]))
    out = clamp_policy(policy)
    expected = np.array([[False, True], [True, False], [True, True]])
    assert np.array_equal(clamped_inputs(mu, policy.u_min, policy.u_max), expected)
    assert np.all(out.K[expected] == 0.0)
    np.testing.assert_array_equal(out.K[~expected], K[~expected])
    np.testing.assert_allclose(out.mu, np.clip(mu, -1.0, 1.0))
    np.testing.assert_allclose(out.k + np.einsum('tij,tj->ti', out.K, mx), out.mu)
