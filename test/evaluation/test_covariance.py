"""Covariance control (method section 6) meets its targets in closed loop."""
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


@pytest.fixture(scope='module')
def pendulum():
    """The README's pendulum run: 200 swing-up iterations, then 300 annealed ones."""
    return cv.run_pendulum(rollouts=100)


def _pooled_terminal_moments(task, policy, chunks: int, size: int = 100_000):
    """Closed-loop terminal mean and covariance from ``chunks * size`` rollouts (seeds 1..)."""
    n, total, outer = 0, np.zeros(task.nx), np.zeros((task.nx, task.nx))
    for seed in range(1, chunks + 1):
        X, _ = cv.monte_carlo(task, policy.K, policy.k, policy.Sigma, size, seed=seed)
        x = X[:, -1]
        n, total, outer = n + x.shape[0], total + x.sum(0), outer + x.T @ x
    mean = total / n
    return mean, (outer - n * np.outer(mean, mean)) / (n - 1), n


@pytest.mark.slow
def test_pendulum_closed_loop_meets_the_readme_claim(pendulum):
    """Sections 6 and 7, the README's claim: after the 200-iteration swing-up and 300
    annealed (``beta = 1 / i``) covariance-control iterations, the closed loop of the
    stochastic policy on the clipped plant has its terminal variances within 1 % of the
    target ``diag(1e-3, 1e-3)`` and its terminal mean within 1e-4 of ``(0, 0)``.

    10,000 rollouts resolve a variance to about 1.4 % (one standard error) and a mean to
    3e-4, too coarse for the claim, so the final policy is re-evaluated with 1e6 rollouts
    (standard errors 0.14 % and 3.2e-5).
    """
    r = pendulum
    assert r.iterations == 300 and r.info['swing_up_iterations'] == 200
    assert r.info['schedule'] == 'anneal' and r.info['final_rollouts'] == 10_000
    # the swing-up ends at 2 pi and is reflected onto the target's upright (theta = 0)
    assert r.info['mirrored'] is True
    assert r.rollouts.shape[1:] == (101, 2)
    target = r.target
    mean, cov, n = _pooled_terminal_moments(r.task, r.solution.policy, chunks=10)
    assert n == 1_000_000
    ratio = np.diag(cov) / np.diag(target.cov)
    assert np.all(np.abs(ratio - 1.0) <= 0.01), ratio
    assert np.all(np.abs(mean - target.mean) <= 1e-4), mean
    assert abs(cov[0, 1]) <= 1e-2 * target.cov[0, 0], cov
    # the run's own 10,000-rollout moments agree within their Monte Carlo error
    se_var = np.sqrt(2.0 / 10_000) * np.diag(cov)
    assert np.all(np.abs(np.diag(r.terminal_cov) - np.diag(cov)) <= 4 * se_var)
    assert np.all(np.abs(r.terminal_mean - mean) <= 4 * np.sqrt(np.diag(cov) / 10_000))


def test_swing_up_stage_is_reflected_onto_the_targets_upright():
    """Section 7 pendulum variant, first stage: the swing-up ends at ``2 pi``; its
    reflection ``theta -> 2 pi - theta``, ``u -> -u`` ends at the target's ``theta = 0``
    and is a trajectory of the same plant (noise-free rollouts of the two input
    sequences from ``x0 = (pi, 0)`` are mirror images), with the same covariances."""
    task = cv.pendulum_task()
    warm, mirrored = cv.swing_up(task)
    assert mirrored is True
    raw = cv.mirror(warm)
    assert abs(raw.state_mean[-1, 0] - 2.0 * np.pi) < 0.05
    assert abs(warm.state_mean[-1, 0] - task.covariance_target.mean[0]) < 0.05
    np.testing.assert_allclose(warm.joint_mean[:, 2], warm.input_mean[:, 0], rtol=0,
                               atol=1e-12)
    np.testing.assert_allclose(warm.joint_mean[:, :2], warm.state_mean[:-1], rtol=0,
                               atol=1e-12)
    np.testing.assert_array_equal(warm.joint_cov, raw.joint_cov)
    np.testing.assert_array_equal(warm.state_cov, raw.state_cov)

    def plant(U):
        x = np.array([task.x0])
        xs = [x[0]]
        for u in U:
            x = task.dynamics(x, u[None])
            xs.append(x[0])
        return np.array(xs)

    offset = np.array([2.0 * np.pi, 0.0])
    np.testing.assert_allclose(plant(warm.input_mean), offset - plant(raw.input_mean),
                               rtol=0, atol=1e-9)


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
