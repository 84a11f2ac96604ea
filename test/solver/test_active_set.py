"""The active-set box prior (i2c_ros.solver.active_set, rule ``active``)."""
import numpy as np
import pytest

from i2c_ros import tasks
from i2c_ros.solver.active_set import active_factor
from i2c_ros.solver.box_prior import box_weights
from i2c_ros.solver.clamp import TOLERANCE, clamped_inputs
from i2c_ros.solver.i2c import I2C


def _factor(m, V, lo=-1.0, hi=1.0, weight=2.0, alpha=1.5):
    ms = np.array([[0.0, m]])
    Ss = np.array([[[1.0, 0.0], [0.0, V]]])
    mean, var = np.empty((1, 1)), np.empty((1, 1))
    active_factor(ms, Ss, 1, np.array([lo]), np.array([hi]), np.array([weight]), alpha,
                  mean, var)
    return mean[0, 0], var[0, 0]


def test_no_factor_inside_the_box():
    for m in (-0.999, 0.0, 0.3, 0.999):
        assert _factor(m, 0.2)[1] == np.inf


def test_on_or_past_a_bound_a_factor_at_that_bound():
    gamma = 1.5 * 2.0
    for m, V, bound in ((1.0, 0.2, 1.0), (2.5, 0.1, 1.0), (-1.0, 0.1, -1.0), (-4.0, 0.3, -1.0)):
        mean, var = _factor(m, V)
        assert mean == bound
        assert var == pytest.approx(np.sqrt(V + (m - bound) ** 2) / gamma)
    # the further past, the looser; a larger weight, the tighter
    assert _factor(3.0, 0.1)[1] > _factor(1.5, 0.1)[1] > _factor(1.5, 0.1, weight=20.0)[1]


def test_unbounded_inputs_get_no_factor():
    w = box_weights(np.array([-1.0, -np.inf]), np.array([3.0, np.inf]), 100.0)
    mean, var = np.empty((1, 2)), np.empty((1, 2))
    ms = np.array([[0.0, 5.0, 50.0]])
    active_factor(ms, np.eye(3)[None], 1, np.array([-1.0, -np.inf]), np.array([3.0, np.inf]),
                  w, 1.0, mean, var)
    assert mean[0, 0] == 3.0 and np.isfinite(var[0, 0]) and var[0, 1] == np.inf


LIMIT = 1.0


def _task():
    A = np.array([[1.0, 0.1], [0.0, 1.0]])
    B = np.array([[0.005], [0.1]])
    return tasks.linear_quadratic(A, B, np.diag([10.0, 1.0]), np.array([[0.01]]),
                                  np.diag([100.0, 10.0]), 8, np.array([2.0, 0.0]),
                                  u_min=-LIMIT, u_max=LIMIT, input_prior_cov=4.0)


def _solve(bounds='active', compiled=True, weight=1e4, iterations=40):
    return I2C(_task(), inference='cubature', mode='feedback', alpha=1.0,
               alpha_adaptive=False, input_bounds=bounds, nuv_weight=weight,
               compiled=compiled).solve(iterations)


def test_the_posterior_and_the_controller_respect_the_bounds():
    """The double integrator's optimum saturates (clip: means about 1.9 times the bound)."""
    sol = _solve()
    assert np.abs(sol.input_mean).max() <= LIMIT * (1 + 1e-3)
    assert np.abs(sol.input_mean).max() >= 0.999 * LIMIT
    policy = sol.policy
    clamped = clamped_inputs(policy.mu, np.array([-LIMIT]), np.array([LIMIT]), TOLERANCE)
    assert clamped.any() and np.all(policy.K[clamped] == 0.0)
    assert np.all(np.abs(policy.mu) <= LIMIT)


def test_a_tight_weight_does_not_freeze_the_free_inputs():
    """The NUV box prior at the same weight holds interior inputs; the active set does not."""
    active, nuv = _solve(), _solve('nuv')
    assert active.expected_cost_history[-1] < 0.9 * nuv.expected_cost_history[-1]


def test_compiled_and_numpy_paths_agree():
    a, b = _solve(), _solve(compiled=False)
    np.testing.assert_allclose(a.joint_mean, b.joint_mean, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(a.policy.K, b.policy.K, rtol=1e-8, atol=1e-9)
