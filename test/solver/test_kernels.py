"""The allocation-free kernels equal their reference computations.

Fused M-step (expected cost in the compiled backward sweep) against ``mstep.expected_cost``;
the compiled EM loop against E-steps driven from Python; the controller read-out, the
selection fast path of the cost update and the small linear algebra against numpy.
"""
import numba
import numpy as np
import pytest

from i2c_ros import I2C, tasks
from i2c_ros.inference.rules import RULES
from i2c_ros.numerics.linalg import (
    cho_solve_right,
    cholesky,
    lower_solve_rows,
    matrix,
    mul_abt,
    upper_solve_rows,
    whitened_norm2,
)
from i2c_ros.solver import cells, constants, estep
from i2c_ros.solver import conditionals as controller
from i2c_ros.solver.mstep import alpha_update, expected_cost
from i2c_ros.solver.passes import Pass


def _spd(rng, n):
    L = rng.standard_normal((n, n))
    return L @ L.T + 0.5 * np.eye(n)


def test_small_linear_algebra_matches_numpy():
    rng = np.random.default_rng(0)
    for n in (1, 3, 6):
        A = _spd(rng, n)
        low = np.full((n, n), np.nan)
        assert cholesky(A, low)
        np.testing.assert_allclose(low, np.linalg.cholesky(A), rtol=1e-12, atol=1e-14)
        B = rng.standard_normal((4, n))
        X = np.empty_like(B)
        cho_solve_right(low, B, X)
        np.testing.assert_allclose(X, np.linalg.solve(A, B.T).T, rtol=1e-10, atol=1e-12)
        d = rng.standard_normal(n)
        q = whitened_norm2(low, d, np.empty(n))
        assert q == pytest.approx(d @ np.linalg.solve(A, d), rel=1e-12)
        work = np.zeros((2, n + 2, n + 2))
        view = work[1, :n, :n]
        assert cholesky(A, view)
        np.testing.assert_array_equal(view, low)
    assert not cholesky(-np.eye(2), np.empty((2, 2)))


@numba.njit
def _fill_views(work, rows, cols):
    a = matrix(work, 1, rows, cols)
    for i in range(rows):
        for j in range(cols):
            a[i, j] = 10 * i + j
    return a[rows - 1, cols - 1]


def test_row_solves_and_products_equal_numpy_and_the_column_forms():
    rng = np.random.default_rng(3)
    n, m = 7, 5
    A = _spd(rng, n)
    low = np.empty((n, n))
    assert cholesky(A, low)
    B = rng.standard_normal((m, n))
    X = B.T.copy()
    lower_solve_rows(low, X)
    upper_solve_rows(low, X)
    ref = np.empty_like(B)
    cho_solve_right(low, B, ref)
    np.testing.assert_array_equal(X.T, ref)
    np.testing.assert_allclose(X.T, np.linalg.solve(A, B.T).T, rtol=1e-10, atol=1e-12)
    C = rng.standard_normal((n, m))
    out = np.full((n, n), np.nan)
    mul_abt(C, C, out, True)
    np.testing.assert_allclose(np.triu(out), np.triu(C @ C.T), rtol=1e-13, atol=1e-14)
    assert np.isnan(out[np.tril_indices(n, -1)]).all()
    full = np.empty((n, 3))
    mul_abt(C, C[:3], full, False)
    np.testing.assert_allclose(full, C @ C[:3].T, rtol=1e-13, atol=1e-14)
    work = cells.workspace(4, 3, 3)
    assert _fill_views(work, 3, 4) == 23.0
    np.testing.assert_array_equal(work[1, :12].reshape(3, 4), 10 * np.arange(3)[:, None]
                                  + np.arange(4))
    with pytest.raises(ValueError, match='too small'):
        _fill_views(work, 5, 5)


def test_cost_update_selection_path_equals_the_dense_products():
    rng = np.random.default_rng(1)
    n, nz = 5, 6
    S = _spd(rng, n)
    m = rng.standard_normal(n)
    Sz = _spd(rng, nz)
    Csz = rng.standard_normal((n, nz)) * 0.1
    mz, zstar = rng.standard_normal(nz), rng.standard_normal(nz)
    Fa = np.zeros((nz, nz))
    Fa[[0, 1, 4, 5, 2, 3], np.arange(nz)] = [1.0, 2.0, 0.5, 3.0, 1.5, 0.7]
    sel = np.empty(nz, np.int64)
    cells.selection(Fa, sel)
    assert (sel >= 0).all()
    dense = np.full(nz, -1, np.int64)
    work = cells.workspace(n, nz, nz)
    out = [(np.empty(n), np.empty((n, n))) for _ in range(2)]
    assert cells.cost_update(m, S, mz, Sz, Csz, zstar, Fa, sel, *out[0], work)
    assert cells.cost_update(m, S, mz, Sz, Csz, zstar, Fa, dense, *out[1], work)
    np.testing.assert_array_equal(out[0][0], out[1][0])
    np.testing.assert_allclose(out[0][1], out[1][1], rtol=0, atol=1e-15)
    prec = Fa @ Fa.T
    G = Csz @ np.linalg.inv(Sz + np.linalg.inv(prec))
    np.testing.assert_allclose(out[0][0], m + G @ (zstar - mz), rtol=1e-10)
    np.testing.assert_allclose(out[0][1], S - G @ Csz.T, rtol=1e-9, atol=1e-12)
    Fa[0, 1] = 0.1
    cells.selection(Fa, sel)
    assert (sel == -1).all()


def _pass_inputs(solver, sol):
    task = solver.task
    c = task.compiled
    return (*c.arguments, solver.settings(), task.x0, task.x0_cov,
            sol.joint_mean.copy(), sol.joint_cov.copy(), solver.cost(sol.alpha),
            solver.terminal(), 0.5)


@pytest.mark.parametrize(('name', 'inference'), [
    ('pendulum', 'cubature'), ('cartpole', 'cubature'), ('pendulum', 'linearize'),
    ('cartpole', 'unscented'), ('linear_covariance', 'cubature')])
def test_fused_mstep_equals_the_reference_expected_cost(name, inference):
    task = tasks.make(name, horizon=25)
    covariance = name == 'linear_covariance'
    solver = I2C(task, inference=inference,
                 covariance_control='anneal' if covariance else 'off',
                 alpha_adaptive=not covariance)
    sol = solver.solve(iterations=3)
    out = Pass.empty(task.horizon, task.nx, task.nu)
    cost = np.empty(2)
    status = estep.forward_backward_compiled(*_pass_inputs(solver, sol), out, cost)
    assert status == constants.OK
    weights = solver.cost()

    def g(pts):
        flat = pts.reshape(-1, pts.shape[-1])
        return task.features(flat[:, :task.nx], flat[:, task.nx:])

    ref = expected_cost(solver.rule, solver.prm, out.ms, out.Ss, out.mT, out.ST, weights.W,
                        solver._zstar, weights.Qf, solver._zTstar, task.nx, g, task.phi_T)
    assert cost[0] == pytest.approx(ref[0], rel=1e-12)
    assert cost[1] == pytest.approx(ref[1], rel=1e-12, abs=1e-300)
    if covariance:
        assert cost[1] == 0.0


def test_compiled_em_loop_equals_python_driven_esteps():
    task = tasks.cartpole(horizon=30)
    solver = I2C(task, inference='cubature', mode='expert', alpha_damping=0.5,
                 schedule='expert')
    fast = solver.solve(iterations=5)
    pm, pS = solver.cold_prior()
    alpha = solver.alpha0
    out = Pass.empty(task.horizon, task.nx, task.nu)
    alphas, costs = [], []
    for it in range(1, 6):
        solver.run_pass(task.x0, task.x0_cov, pm, pS, alpha, 1.0 / it, out)
        running, terminal = solver.expected_cost(out)
        alphas.append(alpha)
        costs.append(running + terminal)
        alpha = alpha_update(alpha, costs[-1], solver._n_obs, solver.options.alpha_damping)
        pm, pS = out.ms.copy(), out.Ss.copy()
    np.testing.assert_allclose(fast.alpha_history, alphas + [alpha], rtol=1e-9)
    np.testing.assert_allclose(fast.expected_cost_history, costs, rtol=1e-9)
    np.testing.assert_allclose(fast.joint_mean, out.ms, rtol=1e-9, atol=1e-12)


def test_controller_readout_equals_numpy():
    sol = I2C(tasks.cartpole(horizon=40)).solve(iterations=3)
    nx = 4
    ms, Ss = sol.joint_mean, sol.joint_cov
    Sx, Sux, Su = Ss[:, :nx, :nx], Ss[:, nx:, :nx], Ss[:, nx:, nx:]
    K = np.swapaxes(np.linalg.solve(Sx, np.swapaxes(Sux, 1, 2)), 1, 2)
    k = ms[:, nx:] - np.einsum('tij,tj->ti', K, ms[:, :nx])
    Sigma = Su - np.einsum('tij,tkj->tik', K, Sux)
    np.testing.assert_allclose(sol.policy.K, K, rtol=1e-7, atol=1e-9 * np.abs(K).max())
    np.testing.assert_allclose(sol.policy.k, k, rtol=1e-7, atol=1e-9 * np.abs(k).max())
    np.testing.assert_allclose(sol.policy.Sigma, 0.5 * (Sigma + np.swapaxes(Sigma, 1, 2)),
                               rtol=1e-6, atol=1e-12)
    inv = np.linalg.inv(Sx)
    np.testing.assert_allclose(sol.policy.Sx_inv, inv, rtol=1e-6, atol=1e-9 * np.abs(inv).max())


def test_controller_falls_back_to_numpy_when_a_state_block_is_not_pd():
    ms = np.zeros((2, 3))
    Ss = np.stack([np.eye(3), np.diag([1.0, -1.0, 1.0])])
    K, k, Sigma, Sxi = (np.empty((2, 1, 2)), np.empty((2, 1)), np.empty((2, 1, 1)),
                        np.empty((2, 2, 2)))
    assert not controller.controller(ms, Ss, 2, K, k, Sigma, Sxi)


def test_linearized_moments_equal_the_explicit_jacobian():
    rng = np.random.default_rng(2)
    n, ny = 4, 3
    m, S = rng.standard_normal(n), _spd(rng, n)
    S = 0.5 * (S + S.T)
    from i2c_ros.inference.linearize import jacobian_moments
    from i2c_ros.inference.rules import make_points, moments, n_points

    rule = RULES['linearize']
    npt = n_points(rule, n)
    pts, wm, wc = np.empty((npt, n)), np.empty(npt), np.empty(npt)
    prm = np.array([1.0, 2.0, 1.0, 1e-6])
    assert make_points(rule, m, S, prm, pts, wm, wc)
    Y = np.ascontiguousarray(np.stack([np.sin(pts[:, 0]) * pts[:, 1], pts[:, 2] ** 2,
                                       np.cos(pts[:, 3])], axis=1))
    my, Syy, Csy = np.empty(ny), np.empty((ny, ny)), np.empty((n, ny))
    moments(rule, m, S, pts, Y, wm, wc, my, Syy, Csy)
    h2 = np.diag(pts[:n]) - np.diag(pts[n:2 * n])
    J = ((Y[:n] - Y[n:2 * n]) / h2[:, None]).T
    np.testing.assert_array_equal(my, Y[2 * n])
    np.testing.assert_allclose(Csy, S @ J.T, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(Syy, J @ S @ J.T, rtol=1e-12, atol=1e-14)
    np.testing.assert_array_equal(Syy, Syy.T)
    J[1, 2] = 0.0
    Csy, Syy = np.empty((n, ny)), np.empty((ny, ny))
    jacobian_moments(S, np.ascontiguousarray(J), Syy, Csy, np.empty(n, np.int64))
    np.testing.assert_allclose(Csy, S @ J.T, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(Syy, J @ S @ J.T, rtol=1e-12, atol=1e-14)
    np.testing.assert_array_equal(Syy, Syy.T)


def test_every_compiled_kernel_releases_the_gil_and_is_cached():
    from numba.core.registry import CPUDispatcher

    from i2c_ros.inference import cubature, linearize, rules, unscented
    from i2c_ros.numerics import linalg
    from i2c_ros.numerics.jit import Entry
    from i2c_ros.solver import em, mstep, passes, terminal
    from i2c_ros.tasks import cartpole, linear, pendulum

    modules = (linalg, cubature, linearize, rules, unscented, pendulum, cartpole, linear, cells,
               passes, terminal, controller, estep, em, mstep)
    found = [v.dispatcher if isinstance(v, Entry) else v for m in modules
             for v in vars(m).values() if isinstance(v, (CPUDispatcher, Entry))]
    assert em.em_compiled.dispatcher in found and controller.controller in found
    assert len(found) > 25
    for dispatcher in found:
        assert dispatcher.targetoptions['nogil'], dispatcher
        assert dispatcher._cache.__class__.__name__ == 'FunctionCache', dispatcher
