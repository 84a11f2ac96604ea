"""The terminal cost reaches the smoother (method section 2, step 4)."""
import numpy as np
import pytest

from i2c_ros import I2C, tasks
from i2c_ros.solver.options import OptionsError


def _gains(lq, riccati, Qf, H=8, **options):
    A, B, Q, R, _ = lq
    task = tasks.linear_quadratic(A, B, Q, R, Qf, horizon=H, x0=[1.0, 1.0, 1.0])
    sol = I2C(task, inference='cubature', mode='feedback', alpha=1.0, alpha_adaptive=False,
              input_prior_cov=1e8, **options).solve(iterations=1)
    return sol, riccati(A, B, Q, R, Qf, H)[0]


def test_terminal_cost_changes_the_gains(lq_system, riccati):
    small, K_small = _gains(lq_system, riccati, 1e-3 * np.eye(3))
    large, K_large = _gains(lq_system, riccati, 1e3 * np.eye(3))
    assert np.abs(small.policy.K[-1] - large.policy.K[-1]).max() > 0.1
    np.testing.assert_allclose(small.policy.K, -K_small, rtol=1e-6, atol=1e-10)
    np.testing.assert_allclose(large.policy.K, -K_large, rtol=1e-6, atol=1e-10)


def test_terminal_posterior_differs_from_prediction(short_pendulum):
    sol = I2C(short_pendulum, mode='open_loop').solve(iterations=3)
    pred_mean, pred_cov = sol.terminal_prediction
    assert np.linalg.norm(pred_cov - sol.state_cov[-1]) > 0.0
    assert np.trace(sol.state_cov[-1]) < np.trace(pred_cov)


def test_unsmoothed_ablation_drops_the_terminal_cost_from_the_gains(lq_system, riccati):
    """``smooth_terminal=False`` (the research code's smoother) gives the LQR gains of
    ``Qf = 0`` whatever ``Qf`` is, on both paths; the terminal posterior is still updated."""
    Qf = 1e3 * np.eye(3)
    _, K_none = _gains(lq_system, riccati, np.zeros((3, 3)))
    for compiled in (True, False):
        sol, _ = _gains(lq_system, riccati, Qf, smooth_terminal=False, compiled=compiled)
        np.testing.assert_allclose(sol.policy.K, -K_none, rtol=1e-6, atol=1e-10)
        assert np.trace(sol.state_cov[-1]) < np.trace(sol.terminal_prediction[1])


def test_unsmoothed_ablation_is_refused_with_covariance_control():
    with pytest.raises(OptionsError, match='smooth_terminal=False applies to the terminal '
                       'cost, not to covariance_control') as err:
        I2C(tasks.linear_covariance(), covariance_control='anneal', alpha_adaptive=False,
            smooth_terminal=False)
    assert set(err.value.reasons) == {'smooth_terminal'}
