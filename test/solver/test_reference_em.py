"""The solver against an independent dense numpy EM written from docs/method.md.

The oracle below shares no code with :mod:`i2c_ros.solver`: per-cell numpy linear
algebra, the spherical cubature of section 3, the E-step of section 2 (FF, FB, expert
with the soft weight), the terminal cost kept apart from the prediction, the RTS
smoother, and the damped M-step of section 5. The compiled solver must reproduce its
gains, posterior and alpha path.
"""
from __future__ import annotations

import numpy as np
import pytest

from i2c_ros import I2C, tasks


def cubature(h, m, S):
    """Mean, covariance and cross-covariance of ``h(s)``, ``s ~ N(m, S)`` (2n points)."""
    n = m.size
    L = np.linalg.cholesky(S)
    P = m + np.sqrt(n) * np.concatenate([L.T, -L.T])
    Y = h(P)
    my = Y.mean(0)
    return my, (Y - my).T @ (Y - my) / (2 * n), (P - m).T @ (Y - my) / (2 * n)


def reference_em(task, mode: str, iterations: int, damping: float, alpha: float):
    """Dense EM of method sections 2 and 5 (CE setting): ``(K, k, ms, alphas, costs)``."""
    nx, nu, H = task.nx, task.nu, task.horizon
    n = nx + nu
    W, Qf = task.W, task.Qf
    zs, zT = task.z_target, task.zT_target
    n_obs = zs.size * H + zT.size

    def g(S):
        return np.concatenate([task.phi(S[:, :nx]), S[:, nx:]], axis=1)

    def f(S):
        return task.dynamics(S[:, :nx], S[:, nx:])

    alphas = [alpha]
    costs = []
    pm = np.zeros((H, n))
    pm[:, nx:] = task.input_prior_mean
    pS = np.zeros((H, n, n))
    pS[:, nx:, nx:] = task.input_prior_cov
    for it in range(iterations):
        mx, Sx = task.x0.copy(), task.x0_cov.copy()
        mf, Sf = np.zeros((H, n)), np.zeros((H, n, n))
        mp, Sp, J = np.zeros((H, nx)), np.zeros((H, nx, nx)), np.zeros((H, n, nx))
        for t in range(H):
            m_s = np.concatenate([mx, pm[t, nx:]])
            S_s = np.zeros((n, n))
            S_s[:nx, :nx] = Sx
            if it == 0 or mode == 'open_loop':
                S_s[nx:, nx:] = pS[t, nx:, nx:]
            else:
                Sbx, Sbux = pS[t, :nx, :nx], pS[t, nx:, :nx]
                d = mx - pm[t, :nx]
                w = 1.0 if mode == 'feedback' else \
                    np.exp(-0.5 * d @ np.linalg.solve(Sbx + Sx, d))
                K = w * np.linalg.solve(Sbx, Sbux.T).T
                m_s[nx:] = pm[t, nx:] + K @ d
                S_s[nx:, nx:] = pS[t, nx:, nx:] - K @ Sbux.T + K @ Sx @ K.T
                S_s[nx:, :nx] = K @ Sx
                S_s[:nx, nx:] = (K @ Sx).T
            mz, Szz, Csz = cubature(g, m_s, S_s)
            G = Csz @ np.linalg.inv(Szz + np.linalg.inv(alpha * W))
            mf[t], Sf[t] = m_s + G @ (zs - mz), S_s - G @ Csz.T
            mx, Syy, Csx = cubature(f, mf[t], Sf[t])
            Sx = 0.5 * (Syy + Syy.T)
            J[t] = Csx @ np.linalg.inv(Sx)
            mp[t], Sp[t] = mx, Sx
        mzT, SzT, CzT = cubature(task.phi_T, mx, Sx)
        G = CzT @ np.linalg.inv(SzT + np.linalg.inv(alpha * Qf))
        mT, ST = mx + G @ (zT - mzT), Sx - G @ CzT.T
        ms, Ss = np.zeros((H, n)), np.zeros((H, n, n))
        nm, nS = mT, ST
        for t in range(H - 1, -1, -1):
            ms[t] = mf[t] + J[t] @ (nm - mp[t])
            Ss[t] = Sf[t] + J[t] @ (nS - Sp[t]) @ J[t].T
            nm, nS = ms[t, :nx], Ss[t, :nx, :nx]
        expected = 0.0
        for t in range(H):
            mz, Szz, _ = cubature(g, ms[t], Ss[t])
            expected += (mz - zs) @ W @ (mz - zs) + np.trace(W @ Szz)
        mz, Szz, _ = cubature(task.phi_T, mT, ST)
        expected += (mz - zT) @ Qf @ (mz - zT) + np.trace(Qf @ Szz)
        costs.append(expected)
        ratio = min(max(expected / n_obs * alpha, damping), 2.0 - damping)
        alpha = alpha / ratio
        alphas.append(alpha)
        pm, pS = ms, Ss
    K = np.array([np.linalg.solve(Ss[t, :nx, :nx], Ss[t, nx:, :nx].T).T for t in range(H)])
    k = ms[:, nx:] - np.einsum('tij,tj->ti', K, ms[:, :nx])
    return K, k, ms, np.array(alphas), np.array(costs)


@pytest.mark.parametrize('name,horizon', [('pendulum', 30), ('cartpole', 40)])
@pytest.mark.parametrize('mode', ['open_loop', 'feedback', 'expert'])
@pytest.mark.parametrize('damping,alpha0', [(0.0, 1.0), (0.95, 1.0), (0.0, None)])
def test_solver_matches_the_independent_reference(name, horizon, mode, damping, alpha0):
    """alpha0 = 1 is far above the M-step's value: every step is clipped, so the damping
    and (on the pendulum) the expert weight decide the result. From the task's alpha0 with
    c = 0 nothing is clipped, so the alpha path is the M-step's own (expected cost, n_obs).
    """
    task = tasks.make(name, horizon=horizon)
    iterations = 6
    alpha = task.alpha0 if alpha0 is None else alpha0
    K, k, ms, alphas, costs = reference_em(task, mode, iterations, damping, alpha)
    if alpha0 is None:
        ratios = alphas[1:] / alphas[:-1]
        assert np.all(ratios > 0.5 + 1e-6)
    sol = I2C(task, inference='cubature', mode=mode, gate='soft', alpha=alpha,
              alpha_damping=damping, compiled=True,
              schedule='expert').solve(iterations=iterations)
    np.testing.assert_allclose(sol.alpha_history, alphas, rtol=1e-9)
    np.testing.assert_allclose(sol.expected_cost_history, costs, rtol=1e-9)
    assert alphas[-1] != alphas[0]
    for ours, ref in [(sol.policy.K, K), (sol.policy.k, k), (sol.joint_mean, ms)]:
        assert np.abs(ours - ref).max() <= 1e-7 * max(1.0, np.abs(ref).max())
