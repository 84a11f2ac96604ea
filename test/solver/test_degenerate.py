"""E-steps on models that make a direction deterministic (method section 2, step 3)."""
import numpy as np
import pytest

from i2c_ros import I2C, tasks

A = np.array([[1.0, 0.1, 0.0], [0.0, 1.0, 0.1], [0.0, 0.0, 0.0]])  # x3 is reset every step
B = np.array([[0.0], [0.1], [0.0]])


@pytest.mark.parametrize('inference', ['linearize', 'cubature'])
@pytest.mark.parametrize('compiled', [True, False])
def test_a_deterministic_state_still_gives_the_lqr_gains(riccati, inference: str,
                                                         compiled: bool) -> None:
    """Under CE ``S_+ = A S' A'`` has a zero variance (``x3' = 0``): without a floor its
    factorisation fails at cell 0; with it the gains are LQR's (those of the model with a
    tiny process noise, which LQR's gains do not depend on)."""
    Q, R, Qf = np.eye(3), np.eye(1), 10 * np.eye(3)
    H = 20
    task = tasks.linear_quadratic(A, B, Q, R, Qf, horizon=H, x0=[1.0, -0.5, 0.3],
                                  x0_cov=0.1 * np.eye(3))
    if not compiled:  # without a compiled model the solver runs the numpy path
        task = task.with_options(compiled=None)
    sol = I2C(task, inference=inference, mode='feedback', certainty_equivalent=True,
              alpha=1.0, alpha_adaptive=False, input_prior_cov=1e8).solve(iterations=1)
    assert sol.extras.get('iterations_this_call') == 1
    K_lqr, _ = riccati(A, B, Q, R, Qf, H)
    # x3 is 0 from cell 1 on: its column of K is unidentified there; compare the others
    rel = np.abs(sol.policy.K[:, :, :2] + K_lqr[:, :, :2]).max() / np.abs(K_lqr).max()
    assert rel < 1e-5
    assert np.all(np.isfinite(sol.policy.K))
    assert np.all(sol.state_cov[1:, 2, 2] >= 0.0)
