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


def _box_qp_by_enumeration(Hm, g, lower, upper):
    """The exact box-QP minimum: every assignment of each coordinate to lower, upper or free."""
    import itertools

    n = g.shape[0]
    best, best_x = np.inf, None
    for kinds in itertools.product((0, 1, 2), repeat=n):
        x = np.zeros(n)
        fixed = np.array([k != 2 for k in kinds])
        x[fixed] = [lower[i] if kinds[i] == 0 else upper[i] for i in range(n) if fixed[i]]
        free = ~fixed
        if free.any():
            rhs = g[free] + Hm[np.ix_(free, fixed)] @ x[fixed]
            x[free] = -np.linalg.solve(Hm[np.ix_(free, free)], rhs)
        if np.all(x >= lower - 1e-12) and np.all(x <= upper + 1e-12):
            value = g @ x + 0.5 * x @ Hm @ x
            if value < best:
                best, best_x = value, x
    return best, best_x


def test_box_qp_equals_the_enumerated_minimum_on_random_problems():
    rng = np.random.default_rng(3)
    for _ in range(40):
        n = int(rng.integers(1, 5))
        M = rng.standard_normal((n, n))
        Hm = M @ M.T + 0.1 * np.eye(n)
        g = 3.0 * rng.standard_normal(n)
        lower, upper = -rng.uniform(0.1, 1.0, n), rng.uniform(0.1, 1.0, n)
        best, best_x = _box_qp_by_enumeration(Hm, g, lower, upper)
        x, status, free, _ = box_qp(Hm, g, lower, upper)
        assert status > 0
        assert g @ x + 0.5 * x @ Hm @ x == pytest.approx(best, abs=1e-9 * (1 + abs(best)))
        np.testing.assert_allclose(x, best_x, atol=1e-6)
        # the free mask is the active set: clamped coordinates sit on a bound
        assert np.all((x[~free] == lower[~free]) | (x[~free] == upper[~free]))


def _brute_force_inputs(task):
    """The box-constrained optimum of a linear-quadratic task by a fine grid and a polish."""
    from scipy.optimize import minimize

    H, nu = task.horizon, task.nu

    def cost(flat):
        us = flat.reshape(H, nu)
        return float(task.cost(rollout(task, us), us))

    axes = [np.linspace(task.u_min[0], task.u_max[0], 21)] * (H * nu)
    grid = np.stack(np.meshgrid(*axes, indexing='ij'), -1).reshape(-1, H, nu)
    xs = np.repeat(task.x0[None], grid.shape[0], 0)
    states = [xs]
    for t in range(H):
        xs = task.dynamics(xs, grid[:, t])
        states.append(xs)
    start = grid[int(np.argmin(task.cost(np.stack(states, 1), grid)))]
    bounds = [(task.u_min[0], task.u_max[0])] * (H * nu)
    res = minimize(cost, start.ravel(), method='L-BFGS-B', bounds=bounds,
                   options={'ftol': 1e-15, 'gtol': 1e-12, 'maxiter': 10000})
    return res.fun, res.x.reshape(H, nu)


def _double_integrator(limit):
    """A double integrator pushed from x0, inputs in ``[-limit, limit]``."""
    A2 = np.array([[1.0, 0.1], [0.0, 1.0]])
    B2 = np.array([[0.005], [0.1]])
    return tasks.linear_quadratic(A2, B2, np.diag([10.0, 1.0]), np.array([[0.01]]),
                                  np.diag([100.0, 10.0]), 4, np.array([2.0, 0.0]),
                                  u_min=-limit, u_max=limit)


@pytest.fixture(scope='module')
def limited_task():
    return _double_integrator(1.0)


def test_box_ilqr_equals_the_brute_force_optimum(limited_task):
    task = limited_task
    free = ilqr(_double_integrator(np.inf), mu_init=0.0)
    assert np.abs(free.us).max() > 2.0  # the unconstrained optimum leaves the box
    best, best_us = _brute_force_inputs(task)
    res = ilqr(task, mu_init=0.0)
    assert res.converged
    assert res.cost == pytest.approx(best, rel=1e-8)
    np.testing.assert_allclose(res.us, best_us, atol=1e-5)
    saturated = np.isclose(np.abs(res.us[:, 0]), 1.0)
    assert saturated.any()
    # box-DDP: a saturated input has no feedback (Tassa et al. 2014, eq. 12)
    assert np.all(res.policy.K[saturated] == 0.0)


def test_clamp_only_ilqr_keeps_gains_on_saturated_inputs(limited_task):
    task = limited_task
    box, clamp = ilqr(task, mu_init=0.0), ilqr(task, mu_init=0.0, limits='clamp')
    assert clamp.name == 'ilqr_clamp' and clamp.info['limits'] == 'clamp'
    assert np.all(np.abs(clamp.us) <= 1.0)
    assert clamp.cost >= box.cost - 1e-9
    saturated = np.isclose(np.abs(clamp.us[:, 0]), 1.0)
    assert np.abs(clamp.policy.K[saturated]).max() > 0.0
    with pytest.raises(ValueError, match='limits'):
        ilqr(task, limits='squash')
