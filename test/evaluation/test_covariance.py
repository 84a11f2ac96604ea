"""Covariance control (method page section 6) meets its targets in closed loop."""
import json
import subprocess
import sys

import numpy as np
import pytest
from scipy.optimize import root

from i2c_ros import I2C, cli
from i2c_ros.evaluation import covariance as cv


@pytest.fixture(scope='module')
def linear():
    return cv.run_linear()


def test_linear_closed_loop_meets_the_kl_bound(linear):
    """Shipped settings (alpha 1e-3, S setting, 30 iterations): KL <= 1e-2."""
    assert linear.kl <= 1e-2
    assert linear.kl_history[14] <= 1e-3  # the authors' code: about 2e-4 in 15
    np.testing.assert_allclose(linear.terminal_mean, [-5.0, -5.0], atol=1e-2)
    np.testing.assert_allclose(linear.terminal_cov, 2.0 * np.eye(2), atol=2e-2)
    assert linear.kl_history.size == 30 and linear.method == 'moments'


def test_exact_moments_match_monte_carlo(linear):
    pol = linear.solution.policy
    X, _ = cv.monte_carlo(linear.task, pol.K, pol.k, pol.Sigma, 40000, seed=3)
    m, S = cv.closed_loop_moments(linear.task, pol.K, pol.k, pol.Sigma)
    np.testing.assert_allclose(X[:, -1].mean(0), m[-1], atol=0.05)
    np.testing.assert_allclose(np.cov(X[:, -1].T), S[-1], atol=0.08)


def _soft_policy(task, model, Lam, eta, alpha):
    """Maximum-entropy LQR with terminal multiplier 1/2 x'Lam x - eta'x (CE backward)."""
    A, B, a = model
    Reff = alpha * task.R + np.linalg.inv(task.input_prior_cov)
    P, p = Lam.copy(), eta.copy()
    H = task.horizon
    K, k, Sig = np.zeros((H, 1, 2)), np.zeros((H, 1)), np.zeros((H, 1, 1))
    for t in range(H - 1, -1, -1):
        S = np.linalg.inv(Reff + B.T @ P @ B)
        r = p - P @ a
        K[t], k[t], Sig[t] = -S @ B.T @ P @ A, S @ B.T @ r, S
        p = A.T @ (np.eye(2) - P @ B @ S @ B.T) @ r
        P = A.T @ P @ A - A.T @ P @ B @ S @ B.T @ P @ A
        P = 0.5 * (P + P.T)
    return K, k, Sig


def test_fixed_point_is_the_constrained_optimum():
    """The iteration converges to the policy of the exact Lagrange multiplier (dual root)."""
    task = cv.linear_task()
    model = cv.affine_model(task)
    alpha = 1e-2
    target = task.covariance_target

    def residual(z):
        Lam = np.array([[z[0], z[1]], [z[1], z[2]]])
        m, S = cv.closed_loop_moments(task, *_soft_policy(task, model, Lam, z[3:], alpha),
                                      model)
        return np.r_[m[-1] - target.mean, S[-1][np.triu_indices(2)] - target.cov[
            np.triu_indices(2)]]

    z = root(residual, np.r_[1.0, 0.0, 1.0, 0.0, 0.0], method='hybr').x
    assert np.abs(residual(z)).max() < 1e-9
    K, k, Sig = _soft_policy(task, model, np.array([[z[0], z[1]], [z[1], z[2]]]), z[3:],
                             alpha)
    sol = I2C(task, mode='feedback', certainty_equivalent=False, alpha=alpha,
              alpha_adaptive=False, covariance_control='exact').solve(iterations=120)
    np.testing.assert_allclose(sol.policy.K, K, atol=1e-6)
    np.testing.assert_allclose(sol.policy.k, k, atol=1e-5)
    np.testing.assert_allclose(sol.policy.Sigma, Sig, rtol=1e-6)


def test_annealed_schedule_also_converges_on_the_linear_system():
    r = cv.run_linear(iterations=30, schedule='anneal')
    assert r.kl <= 1e-2 and r.kl_history[-1] < r.kl_history[0] / 100


def test_pendulum_closed_loop_reaches_the_target():
    """Factor 2 on each variance, mean within 0.05 (Monte Carlo, clipped plant)."""
    r = cv.run_pendulum(iterations=15, schedule='exact', rollouts=300, final_rollouts=4000)
    target = r.target
    assert np.all(np.abs(r.terminal_mean - target.mean) <= 0.05)
    ratio = np.diag(r.terminal_cov) / np.diag(target.cov)
    assert np.all((ratio >= 0.5) & (ratio <= 2.0)), ratio
    assert r.info['mirrored'] in (True, False)
    assert r.rollouts.shape[1:] == (101, 2)


def test_unknown_schedule_is_rejected():
    with pytest.raises(ValueError, match='covariance_control'):
        I2C(cv.linear_task(), covariance_control='sometimes')


def test_cli_json_keys():
    out = subprocess.run([sys.executable, '-m', 'i2c_ros.cli', 'covariance', '--task', 'linear',
                          '--iterations', '15', '--json'], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    assert set(result) == {'kl', 'terminal_mean', 'terminal_cov', 'iterations', 'kl_history'}
    assert result['iterations'] == 15 and len(result['kl_history']) == 15
    assert result['kl'] <= 1e-2 and np.shape(result['terminal_cov']) == (2, 2)


@pytest.mark.parametrize('args, message', [
    (['--task', 'acrobot'], "unknown task 'acrobot'"),
    (['--schedule', 'sometimes'], "unknown schedule 'sometimes'"),
    (['--task', 'pendulum', '--alpha', '0.1'], 'linear task only'),
    (['--iterations', '0'], '--iterations'),
])
def test_bad_arguments_one_line_nonzero_exit(args, message, capsys):
    code = cli.main(['covariance', *args])
    err = capsys.readouterr().err.strip().splitlines()
    assert code != 0
    assert len(err) == 1 and err[0].startswith('i2c-ros covariance: error:')
    assert message in err[0]


def test_plot_is_written(linear, tmp_path):
    path = tmp_path / 'cc.png'
    cv.plot(linear, str(path))
    assert path.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
