"""GPS: KL bound per iteration, expected-cost improvement, LQR fixed point."""
import numpy as np
import pytest

from i2c_ros import tasks
from i2c_ros.baselines import gps
from i2c_ros.baselines.gps import Controller, expected_kl
from i2c_ros.baselines.gps_step import step_multiplier

KL_TOL = 0.05


@pytest.fixture(scope='module')
def pendulum_run():
    task = tasks.pendulum(horizon=30)
    return task, gps(task, epsilon=5.0, max_iter=15, kl_tol=KL_TOL, entropy=1.0,
                     step_rule='fixed')


def test_gps_respects_kl_bound_every_iteration(pendulum_run):
    _, res = pendulum_run
    assert len(res.kl) == res.iterations == 15
    assert res.epsilon == [5.0] * 15
    assert max(res.kl) <= 5.0 * (1 + KL_TOL)
    # the bound is active (the step is as large as allowed) in most iterations
    assert np.mean(np.array(res.kl) >= 5.0 * (1 - KL_TOL)) > 0.5
    assert all(np.isfinite(res.eta)) and min(res.eta) > 0


def test_gps_improves_expected_cost(pendulum_run):
    task, res = pendulum_run
    e = np.array(res.expected_cost)
    assert e[-1] < 0.9 * e[0]
    assert res.cost_history == res.expected_cost
    assert res.deterministic_costs[-1] < res.deterministic_costs[0]
    assert res.cost == pytest.approx(res.deterministic_costs[-1])
    np.testing.assert_allclose(res.policy.Sigma, res.controller.C)


def test_expected_kl_closed_form_matches_monte_carlo():
    rng = np.random.default_rng(1)
    H, nx, nu = 3, 2, 1
    p = Controller(rng.standard_normal((H, nu, nx)), rng.standard_normal((H, nu)),
                   np.full((H, nu, nu), 0.7))
    q = Controller(rng.standard_normal((H, nu, nx)), rng.standard_normal((H, nu)),
                   np.full((H, nu, nu), 1.3))
    mu = rng.standard_normal((H + 1, nx))
    S = np.repeat((0.3 * np.eye(nx))[None], H + 1, 0)
    kl = expected_kl(p, q, np.linalg.inv(q.C), mu, S)
    x = mu[:H, None, :] + np.sqrt(0.3) * rng.standard_normal((H, 200000, nx))
    m1 = np.einsum('tij,tbj->tbi', p.K, x) + p.k[:, None]
    m2 = np.einsum('tij,tbj->tbi', q.K, x) + q.k[:, None]
    mc = 0.5 * (0.7 / 1.3 - 1 + np.log(1.3 / 0.7) + (m1 - m2) ** 2 / 1.3).mean(axis=1).sum()
    assert kl == pytest.approx(mc, rel=1e-2)


def test_gps_reaches_lqr_on_linear_gaussian_task():
    A = np.array([[1.0, 0.1], [0.0, 1.0]])
    B = np.array([[0.0], [0.1]])
    H = 15
    task = tasks.linear_quadratic(A, B, np.eye(2), 0.1, 10 * np.eye(2), H, [1.0, 0.0],
                                  process_noise=1e-4, input_prior_cov=1.0)
    P = 10 * np.eye(2)
    L = []
    for _ in range(H):
        L.append(np.linalg.solve(0.1 + B.T @ P @ B, B.T @ P @ A))
        P = np.eye(2) + A.T @ P @ (A - B @ L[-1])
    L = np.array(L[::-1])
    res = gps(task, epsilon=20.0, max_iter=40, tol=0.0, step_rule='fixed')
    np.testing.assert_allclose(res.policy.K, -L, atol=2e-2 * np.abs(L).max())
    np.testing.assert_allclose(res.policy.k, 0.0, atol=1e-3)
    assert max(res.kl) <= 20.0 * (1 + KL_TOL)
    # the adaptive step (default, base 0.2 H = 3) gets there too, in fewer iterations
    adaptive = gps(task, max_iter=25, tol=0.0)
    assert adaptive.epsilon[0] == pytest.approx(0.2 * H)
    np.testing.assert_allclose(adaptive.policy.K, -L, atol=2e-2 * np.abs(L).max())
    np.testing.assert_allclose(adaptive.policy.k, 0.0, atol=1e-3)


def test_gps_taylor_linearisation_and_bad_options():
    task = tasks.pendulum(horizon=20)
    res = gps(task, epsilon=3.0, max_iter=5, linearization='taylor', step_rule='fixed')
    assert max(res.kl) <= 3.0 * (1 + KL_TOL)
    assert res.expected_cost[-1] < res.expected_cost[0]
    with pytest.raises(ValueError, match='linearization'):
        gps(task, linearization='unscented')
    with pytest.raises(ValueError, match='epsilon'):
        gps(task, epsilon=0.0)
    with pytest.raises(ValueError, match='step_rule'):
        gps(task, step_rule='trust-region')


def test_adaptive_step_follows_the_ratio_rule():
    """Each bound is the previous one times the rule's factor of the recorded improvements."""
    task = tasks.pendulum(horizon=40)
    res = gps(task, max_iter=12, tol=0.0)
    assert res.info['step_rule'] == 'adaptive'
    assert res.epsilon[0] == pytest.approx(0.2 * 40)
    mult = 1.0
    for i in range(res.iterations - 1):
        mult = step_multiplier(res.predicted_improvement[i], res.actual_improvement[i], mult)
        assert res.epsilon[i + 1] == pytest.approx(0.2 * 40 * mult, rel=1e-12)
    assert len(set(np.round(res.epsilon, 9))) > 1  # the step did change
    assert all(kl <= eps * (1 + KL_TOL) for kl, eps in zip(res.kl, res.epsilon))


def test_predicted_improvement_is_exact_on_a_linear_gaussian_task():
    """Linear dynamics, quadratic cost, no limits: the local model is the task itself, so
    the predicted and the actual improvement agree and the step grows (factor 5 capped)."""
    A = np.array([[1.0, 0.1], [0.0, 1.0]])
    B = np.array([[0.0], [0.1]])
    task = tasks.linear_quadratic(A, B, np.eye(2), 0.1, 10 * np.eye(2), 15, [1.0, 0.0],
                                  process_noise=1e-2, input_prior_cov=1.0)
    res = gps(task, max_iter=3, tol=0.0)
    np.testing.assert_allclose(res.predicted_improvement, res.actual_improvement,
                               rtol=1e-6, atol=1e-8)
    assert res.epsilon[1] == pytest.approx(5 * res.epsilon[0])
