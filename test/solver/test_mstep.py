"""M-step for alpha, its damping and freeze (method section 5)."""
import numpy as np
import pytest

from i2c_ros import I2C, tasks
from i2c_ros.solver.mstep import alpha_update


def test_alpha_update_clips_the_inverse_ratio():
    assert alpha_update(1.0, 10.0, 10, 0.0) == pytest.approx(1.0)
    assert alpha_update(1.0, 1.0, 10, 0.0) == pytest.approx(10.0)
    assert alpha_update(1.0, 100.0, 10, 0.0) == pytest.approx(0.5)
    assert alpha_update(1.0, 100.0, 10, 0.9) == pytest.approx(1 / 1.1)
    assert alpha_update(1.0, 1.0, 10, 0.9) == pytest.approx(1 / 0.9)
    assert alpha_update(2.0, 1.0, 10, 1.0) == 2.0


def test_freeze_keeps_alpha_and_adaptive_moves_it(short_pendulum):
    frozen = I2C(short_pendulum, alpha=0.3, alpha_adaptive=False).solve(iterations=5)
    assert np.all(frozen.alpha_history == 0.3)
    adaptive = I2C(short_pendulum, alpha=0.01, alpha_damping=0.0).solve(iterations=5)
    assert adaptive.alpha_history.shape == (6,)
    assert adaptive.alpha != 0.01


def test_expected_cost_matches_monte_carlo_of_the_posterior(lq_system):
    A, B, Q, R, Qf = lq_system
    task = tasks.linear_quadratic(A, B, Q, R, Qf, horizon=6, x0=[1.0, -1.0, 0.5],
                                  x0_cov=0.05 * np.eye(3), input_prior_cov=1.0)
    sol = I2C(task, mode='feedback', alpha=1.0, alpha_adaptive=False).solve(iterations=1)
    rng = np.random.default_rng(1)
    n = 200_000
    total = 0.0
    for t in range(6):
        s = rng.multivariate_normal(sol.joint_mean[t], sol.joint_cov[t], size=n)
        e = task.features(s[:, :3], s[:, 3:]) - task.z_target
        total += np.einsum('bi,ij,bj->b', e, task.W, e).mean()
    xT = rng.multivariate_normal(sol.state_mean[-1], sol.state_cov[-1], size=n)
    total += np.einsum('bi,ij,bj->b', xT, Qf, xT).mean()
    assert sol.expected_cost == pytest.approx(total, rel=5e-3)
