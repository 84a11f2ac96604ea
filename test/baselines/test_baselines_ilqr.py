"""iLQR (box-DDP) against the Riccati solution and on the pendulum swing-up."""
import numpy as np
import pytest

from i2c_ros import tasks
from i2c_ros.baselines import ilqr, tpfc, tvlqr
from i2c_ros.baselines.derivatives import rollout
from i2c_ros.baselines.ilqr import box_qp
from i2c_ros.baselines.lqr import deterministic_cost, upright_cosine

A = np.array([[1.0, 0.1, 0.0], [0.0, 1.0, 0.1], [0.02, 0.0, 0.98]])
B = np.array([[0.0, 0.0], [0.1, 0.0], [0.0, 0.05]])
Q = np.diag([1.0, 0.5, 2.0])
R = np.diag([0.1, 0.3])
QF = 10.0 * np.eye(3)
X0 = np.array([1.0, -0.5, 2.0])
H = 25


@pytest.fixture(scope='module')
def lq_task():
    return tasks.linear_quadratic(A, B, Q, R, QF, H, X0)


def test_ilqr_equals_riccati_on_linear_quadratic(lq_task, riccati):
    L, P0 = riccati(A, B, Q, R, QF, H)
    res = ilqr(lq_task, mu_init=0.0)
    assert res.converged and res.iterations <= 2
    assert res.cost == pytest.approx(X0 @ P0 @ X0, rel=1e-9)
    # the policy's gain is the negative of the textbook LQR gain
    np.testing.assert_allclose(res.policy.K, -L, atol=1e-7)
    x, u = X0.copy(), []
    for t in range(H):
        u.append(-L[t] @ x)
        x = A @ x + B @ u[-1]
    np.testing.assert_allclose(res.us, np.array(u), atol=1e-7)


def test_tvlqr_on_exact_hessians_equals_riccati(riccati):
    L, _ = riccati(A, B, Q, R, QF, H)
    K, P = tvlqr(np.repeat(A[None], H, 0), np.repeat(B[None], H, 0),
                 np.repeat(2 * Q[None], H, 0), np.repeat(2 * R[None], H, 0),
                 np.zeros((H, 2, 3)), 2 * QF)
    np.testing.assert_allclose(K, -L, atol=1e-10)


def test_box_qp_clamps_and_matches_unconstrained_when_inactive():
    Hm = np.array([[2.0, 0.5], [0.5, 1.0]])
    g = np.array([-10.0, 0.2])
    x, status, free, _ = box_qp(Hm, g, np.array([-1.0, -1.0]), np.array([1.0, 1.0]))
    assert status > 0
    assert x[0] == 1.0 and not free[0]
    # free coordinate is the conditional minimiser given the clamped one
    assert x[1] == pytest.approx(-(g[1] + Hm[1, 0] * 1.0) / Hm[1, 1])
    x, _, free, _ = box_qp(Hm, g, np.full(2, -100.0), np.full(2, 100.0))
    np.testing.assert_allclose(x, -np.linalg.solve(Hm, g), atol=1e-10)
    assert free.all()


@pytest.fixture(scope='module')
def pendulum_pair():
    task = tasks.pendulum()
    return task, ilqr(task), tpfc(task)


def test_ilqr_and_tpfc_agree_on_pendulum_swing_up(pendulum_pair):
    task, a, b = pendulum_pair
    assert a.converged and b.converged
    ca, xa, _ = deterministic_cost(task, a.policy)
    cb, xb, _ = deterministic_cost(task, b.policy)
    assert ca == pytest.approx(cb, rel=1e-2)
    assert upright_cosine(task, xa) > 0.99 and upright_cosine(task, xb) > 0.99
    # both reach the method's (docs/method.md) floor, 12.59e3 (section 9)
    assert ca == pytest.approx(12.59e3, rel=5e-3)


def test_ilqr_respects_limits_and_policy_reproduces_nominal(pendulum_pair):
    task, a, _ = pendulum_pair
    assert np.all(a.us <= task.u_max) and np.all(a.us >= task.u_min)
    assert np.isclose(np.abs(a.us).max(), 2.0)  # the limit is active in the swing-up
    np.testing.assert_allclose(rollout(task, a.us), a.xs, atol=1e-9)
    _, xs, us = deterministic_cost(task, a.policy)
    np.testing.assert_allclose(xs, a.xs, atol=1e-9)
    assert a.cost_history[0] > a.cost_history[-1] == pytest.approx(a.cost)
    assert np.all(np.diff(a.cost_history) <= 1e-9)


def test_ilqr_and_tpfc_agree_on_short_cartpole_swing_up():
    task = tasks.cartpole(horizon=100, dt=0.02)
    a, b = ilqr(task), tpfc(task)
    assert a.converged and b.converged
    assert a.cost == pytest.approx(b.cost, rel=1e-2)
    assert upright_cosine(task, a.xs) > 0.99


def test_ilqr_leaves_the_hanging_cartpole_saddle():
    """Gauss-Newton sees theta = pi as a minimum; one tiny first step must not stop it."""
    task = tasks.cartpole()
    res = ilqr(task)
    assert res.cost_history[1] / res.cost_history[0] > 1 - 1e-6  # the tiny first step
    assert res.converged and res.cost < 0.4 * res.cost_history[0]
    assert upright_cosine(task, res.xs) > 0.99
