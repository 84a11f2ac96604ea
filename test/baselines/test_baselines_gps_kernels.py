"""GPS kernels: the compiled passes equal the numpy formulas they replaced (to rounding)."""
import importlib

import numpy as np
import pytest

from i2c_ros import tasks
from i2c_ros.baselines.derivatives import quadratize_cost
from i2c_ros.baselines.lqr import deterministic_cost

gps_module = importlib.import_module('i2c_ros.baselines.gps')
Controller = gps_module.Controller


def _sym(S):
    return 0.5 * (S + np.swapaxes(S, -1, -2))


def reference_backward(dist, cq, prev, prev_Cinv, eta, entropy):
    """The numpy backward pass of the GPS baseline before it was compiled."""
    H, nx, n = dist.F.shape
    nu = n - nx
    K, k, C = np.empty((H, nu, nx)), np.empty((H, nu)), np.empty((H, nu, nu))
    V = cq.lxx_T
    v = cq.lx_T - cq.lxx_T @ dist.mu_x[H]
    for t in range(H - 1, -1, -1):
        mu_s = np.concatenate([dist.mu_x[t], dist.mu_u[t]])
        Hs = np.block([[cq.lxx[t], cq.lux[t].T], [cq.lux[t], cq.luu[t]]])
        hs = np.concatenate([cq.lx[t], cq.lu[t]]) - Hs @ mu_s
        Ci, Kp, kp = prev_Cinv[t], prev.K[t], prev.k[t]
        CiK = Ci @ Kp
        Hs = Hs + eta * np.block([[Kp.T @ CiK, -CiK.T], [-CiK, Ci]])
        hs = hs + eta * np.concatenate([CiK.T @ kp, -Ci @ kp])
        Ft = dist.F[t]
        FV = Ft.T @ V
        Qss = Hs + FV @ Ft
        qs = hs + FV @ dist.c[t] + Ft.T @ v
        Quu_inv = np.linalg.inv(_sym(Qss[nx:, nx:]))
        Qux = Qss[nx:, :nx]
        K[t] = -Quu_inv @ Qux
        k[t] = -Quu_inv @ qs[nx:]
        C[t] = _sym((eta + entropy) * Quu_inv)
        V = _sym(Qss[:nx, :nx] + Qux.T @ K[t])
        v = qs[:nx] + Qux.T @ k[t]
    return Controller(K, k, C)


def reference_marginals(dist, ctrl, x0, x0_cov):
    H, nx, _ = dist.F.shape
    mu, S = np.empty((H + 1, nx)), np.empty((H + 1, nx, nx))
    mu[0], S[0] = x0, x0_cov
    for t in range(H):
        Fx, Fu = dist.F[t][:, :nx], dist.F[t][:, nx:]
        Acl = Fx + Fu @ ctrl.K[t]
        mu[t + 1] = Acl @ mu[t] + Fu @ ctrl.k[t] + dist.c[t]
        S[t + 1] = _sym(Acl @ S[t] @ Acl.T + Fu @ ctrl.C[t] @ Fu.T + dist.N[t])
    return mu, S


def reference_kl(new, prev, prev_Cinv, mu_x, S_x):
    nu, H = new.k.shape[1], new.k.shape[0]
    D = new.K - prev.K
    m = np.einsum('tij,tj->ti', D, mu_x[:H]) + new.k - prev.k
    quad = np.einsum('ti,tij,tj->t', m, prev_Cinv, m)
    spread = np.einsum('tai,tab,tbj,tji->t', D, prev_Cinv, D, S_x[:H])
    trace = np.einsum('tij,tji->t', prev_Cinv, new.C)
    logdet = np.linalg.slogdet(prev.C)[1] - np.linalg.slogdet(new.C)[1]
    return float(0.5 * np.sum(trace - nu + logdet + quad + spread))


@pytest.fixture(scope='module', params=['pendulum', 'cartpole'])
def state(request):
    """A task after a few GPS iterations (feedback gains and a spread distribution)."""
    task = getattr(tasks, request.param)(horizon=40)
    res = gps_module.gps(task, max_iter=4, tol=0.0)
    return task, res.controller, res.distribution


@pytest.mark.parametrize('eta', [1e-3, 1.0, 300.0])
def test_dual_evaluation_equals_the_numpy_passes(state, eta):
    task, prev, dist = state
    step = gps_module.kl_step(task, dist, prev, epsilon=1e9, eta=eta, max_evals=1,
                              entropy=10.0)
    cq = quadratize_cost(task, dist.mu_x, dist.mu_u)
    prev_Cinv = np.linalg.inv(prev.C)
    ref = reference_backward(dist, cq, prev, prev_Cinv, eta, 10.0)
    for got, want in zip((step.controller.K, step.controller.k, step.controller.C),
                         (ref.K, ref.k, ref.C)):
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12 * np.abs(want).max())
    mu, S = reference_marginals(dist, ref, task.x0, task.x0_cov)
    np.testing.assert_allclose(step.mu_x, mu, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(step.S_x, S, rtol=1e-9, atol=1e-14)
    assert step.kl == pytest.approx(reference_kl(ref, prev, prev_Cinv, mu, S), rel=1e-9)
    assert step.eta == eta and step.evaluations == 1


def test_compiled_propagation_equals_numpy(state):
    task, ctrl, _ = state
    compiled = gps_module.propagate(task, ctrl)
    plain_task = task.with_options(compiled=None)
    plain = gps_module.propagate(plain_task, ctrl)
    for name in ('mu_x', 'S_x', 'mu_u', 'S_u', 'F', 'c', 'N'):
        a, b = getattr(compiled, name), getattr(plain, name)
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-10 * max(np.abs(b).max(), 1.0))
    assert compiled.expected_cost == pytest.approx(plain.expected_cost, rel=1e-12)
    cost, xs, us = gps_module.noiseless_rollout(task, ctrl, compiled)
    want = deterministic_cost(task, gps_module._policy(task, ctrl, compiled))
    assert cost == pytest.approx(want[0], rel=1e-12)
    np.testing.assert_allclose(xs, want[1], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(us, want[2], rtol=1e-12, atol=1e-12)
    assert gps_module.noiseless_rollout(plain_task, ctrl, plain)[0] == pytest.approx(cost)


def test_backward_pass_reports_an_indefinite_quu():
    task = tasks.pendulum(horizon=10)
    res = gps_module.gps(task, max_iter=1, tol=0.0)
    dist = res.distribution
    cq = quadratize_cost(task, dist.mu_x, dist.mu_u)
    bad = cq.__class__(**{**cq.__dict__, 'luu': -1e6 * np.ones_like(cq.luu)})
    from i2c_ros.baselines import gps_kernels
    H, nu, nx = res.controller.K.shape
    out = [np.empty((H, nu, nx)), np.empty((H, nu)), np.empty((H, nu, nu)), np.empty(H)]
    ok = gps_kernels.backward_pass(dist.F, dist.c, dist.mu_x, dist.mu_u, bad.lx, bad.lu,
                                   bad.lxx, bad.luu, bad.lux, bad.lx_T, bad.lxx_T,
                                   res.controller.K, res.controller.k,
                                   np.linalg.inv(res.controller.C), 0.0, 0.0, *out)
    assert not ok
