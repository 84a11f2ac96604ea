"""One E-step on an LQ problem gives the finite-horizon LQR gains (method section 2)."""
import numpy as np
import pytest

from i2c_ros import I2C, tasks


@pytest.mark.parametrize('inference', ['linearize', 'cubature', 'unscented'])
@pytest.mark.parametrize('alpha', [1e-2, 1.0, 50.0])
@pytest.mark.parametrize('compiled', [True, False])
def test_one_estep_is_lqr(lq_system, riccati, inference, alpha, compiled):
    """A flat input prior (variance ``1e8 / alpha``): the gains equal LQR's to 1e-6.

    The prior's precision against ``alpha R`` biases the gains by about ``1 / (alpha
    prior_cov)``, and the update's cancellation costs about ``eps alpha prior_cov``; with
    ``alpha prior_cov = 1e8`` both stay below 1e-7.
    """
    A, B, Q, R, Qf = lq_system
    H = 25
    task = tasks.linear_quadratic(A, B, Q, R, Qf, horizon=H, x0=[1.0, -0.5, 0.3],
                                  x0_cov=0.1 * np.eye(3))
    flat = task.with_options(input_prior_cov=np.eye(2) * (1e8 / alpha))
    sol = I2C(flat, inference=inference, mode='feedback', certainty_equivalent=True,
              alpha=alpha, alpha_adaptive=False, input_prior_mean=0.0,
              compiled=compiled).solve(iterations=1)
    K_lqr, _ = riccati(A, B, Q, R, Qf, H)
    rel = np.abs(sol.policy.K + K_lqr).max() / np.abs(K_lqr).max()
    assert rel < 1e-6
    assert sol.policy.K.shape == (H, 2, 3)
    assert sol.policy.k.shape == (H, 2)
    assert np.abs(sol.policy.k).max() < 1e-5 * np.abs(K_lqr).max()


def test_alpha_scales_only_the_conditional_covariance(lq_system):
    A, B, Q, R, Qf = lq_system
    H = 10
    task = tasks.linear_quadratic(A, B, Q, R, Qf, horizon=H, x0=[1.0, 0.0, 0.0])
    sols = [I2C(task, inference='cubature', mode='feedback', alpha=a, alpha_adaptive=False,
                input_prior_cov=1e8).solve(iterations=1) for a in (0.5, 2.0)]
    np.testing.assert_allclose(sols[0].policy.K, sols[1].policy.K, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(sols[0].input_cov_conditional,
                               4.0 * sols[1].input_cov_conditional, rtol=1e-5, atol=1e-12)
    expected_last = np.linalg.inv(2.0 * (R + B.T @ Qf @ B))
    np.testing.assert_allclose(sols[1].input_cov_conditional[-1], expected_last, rtol=1e-5,
                               atol=1e-12)
