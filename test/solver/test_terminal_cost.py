"""The terminal cost reaches the smoother (method section 2, step 4)."""
import numpy as np

from i2c_ros import I2C, tasks


def _gains(lq, riccati, Qf, H=8):
    A, B, Q, R, _ = lq
    task = tasks.linear_quadratic(A, B, Q, R, Qf, horizon=H, x0=[1.0, 1.0, 1.0])
    sol = I2C(task, inference='cubature', mode='feedback', alpha=1.0, alpha_adaptive=False,
              input_prior_cov=1e8).solve(iterations=1)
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
