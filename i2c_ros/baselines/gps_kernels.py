"""Compiled passes of the GPS baseline: backward pass, linear marginals, expected KL.

Method section 8 (the (S, FB) baseline); the formulas are those of
:mod:`i2c_ros.baselines.gps` (Levine & Abbeel 2014, section 3.1 and eq. 3): one
evaluation of the dual function at ``eta`` is a max-entropy LQG backward pass on the cost
``J - eta log p^(u|x)`` (:func:`backward_pass`), the state marginals of the new controller
on the same local linear-Gaussian model (:func:`linear_marginals`) and the closed-form
expected KL to the previous controller (:func:`expected_kl`); :func:`dual_evaluation`
runs the three in one call. The dual search of ``kl_step`` evaluates it some ten times
per iteration over the whole horizon, which in numpy was most of an iteration's time.

The kernels allocate only their small per-step temporaries; all arrays are float64 and
C-contiguous. Positive-definiteness of ``Quu`` is tested by a Cholesky factorisation
written out here (a failed factorisation returns ``False`` instead of raising).
"""
from __future__ import annotations

from collections.abc import Callable

import numpy as np

from i2c_ros.inference.cubature import cubature_points
from i2c_ros.numerics.jit import entry, kernel
from i2c_ros.numerics.linalg import cholesky
from i2c_ros.tasks.model import DYNAMICS_TYPE

JITTER = 1e-12


@kernel
def _chol_inverse(L: np.ndarray) -> np.ndarray:
    """``(L L')^-1`` from the lower Cholesky factor ``L``."""
    n = L.shape[0]
    Linv = np.zeros((n, n))
    for j in range(n):
        Linv[j, j] = 1.0 / L[j, j]
        for i in range(j + 1, n):
            s = 0.0
            for p in range(j, i):
                s -= L[i, p] * Linv[p, j]
            Linv[i, j] = s / L[i, i]
    return Linv.T @ Linv


@kernel
def backward_pass(F: np.ndarray, c: np.ndarray, mu_x: np.ndarray, mu_u: np.ndarray,
                  lx: np.ndarray, lu: np.ndarray, lxx: np.ndarray, luu: np.ndarray,
                  lux: np.ndarray, lx_T: np.ndarray, lxx_T: np.ndarray, K_prev: np.ndarray,
                  k_prev: np.ndarray, Cinv_prev: np.ndarray, eta: float, entropy: float,
                  K: np.ndarray, k: np.ndarray, C: np.ndarray, logdet_C: np.ndarray) -> bool:
    """Max-entropy LQG backward pass into ``K, k, C`` (and ``log det C_t``); ``False`` if not PD.

    Absolute coordinates on the affine model ``x' = F s + c``; stage cost the Gauss-Newton
    quadratisation about ``mu_s = [mu_x; mu_u]`` plus ``-eta log p^(u|x)``; ``C_t = (eta +
    entropy) Quu^-1`` (Levine & Abbeel 2014, eq. 3).
    """
    H, nx, n = F.shape
    nu = n - nx
    V = lxx_T.copy()
    v = lx_T - lxx_T @ mu_x[H]
    Hs = np.empty((n, n))
    hs = np.empty(n)
    mu_s = np.empty(n)
    L = np.zeros((nu, nu))
    temperature = eta + entropy
    for t in range(H - 1, -1, -1):
        mu_s[:nx] = mu_x[t]
        mu_s[nx:] = mu_u[t]
        Ci = Cinv_prev[t]
        Kp = K_prev[t]
        CiK = Ci @ Kp
        KCiK = Kp.T @ CiK
        Hs[:nx, :nx] = lxx[t]
        Hs[nx:, :nx] = lux[t]
        Hs[:nx, nx:] = lux[t].T
        Hs[nx:, nx:] = luu[t]
        hs[:nx] = lx[t]
        hs[nx:] = lu[t]
        hs -= Hs @ mu_s
        Hs[:nx, :nx] += eta * KCiK
        Hs[nx:, :nx] -= eta * CiK
        Hs[:nx, nx:] -= eta * CiK.T
        Hs[nx:, nx:] += eta * Ci
        kp = k_prev[t]
        hs[:nx] += eta * (CiK.T @ kp)
        hs[nx:] -= eta * (Ci @ kp)
        Ft = F[t]
        FV = Ft.T @ V
        Qss = Hs + FV @ Ft
        qs = hs + FV @ c[t] + Ft.T @ v
        Quu = 0.5 * (Qss[nx:, nx:] + Qss[nx:, nx:].T)
        if not cholesky(Quu, L):
            return False
        Quu_inv = _chol_inverse(L)
        Qux = np.ascontiguousarray(Qss[nx:, :nx])
        Kt = -(Quu_inv @ Qux)
        kt = -(Quu_inv @ qs[nx:])
        Ct = temperature * Quu_inv
        C[t] = 0.5 * (Ct + Ct.T)
        K[t] = Kt
        k[t] = kt
        logdet = nu * np.log(temperature)
        for i in range(nu):
            logdet -= 2.0 * np.log(L[i, i])
        logdet_C[t] = logdet
        Vn = Qss[:nx, :nx] + Qux.T @ Kt
        V = 0.5 * (Vn + Vn.T)
        v = qs[:nx] + Qux.T @ kt
    return True


@kernel
def linear_marginals(F: np.ndarray, c: np.ndarray, N: np.ndarray, K: np.ndarray,
                     k: np.ndarray, C: np.ndarray, x0: np.ndarray, x0_cov: np.ndarray,
                     mu: np.ndarray, S: np.ndarray) -> None:
    """State marginals ``mu (H+1, nx)``, ``S (H+1, nx, nx)`` of ``(K, k, C)`` on the model."""
    H, nx, n = F.shape
    mu[0] = x0
    S[0] = x0_cov
    for t in range(H):
        Fx = np.ascontiguousarray(F[t, :, :nx])
        Fu = np.ascontiguousarray(F[t, :, nx:])
        Acl = Fx + Fu @ K[t]
        mu[t + 1] = Acl @ mu[t] + Fu @ k[t] + c[t]
        St = Acl @ S[t] @ Acl.T + Fu @ C[t] @ Fu.T + N[t]
        S[t + 1] = 0.5 * (St + St.T)


@kernel
def expected_kl(K: np.ndarray, k: np.ndarray, C: np.ndarray, logdet_C: np.ndarray,
                K_prev: np.ndarray, k_prev: np.ndarray, Cinv_prev: np.ndarray,
                logdet_C_prev: np.ndarray, mu_x: np.ndarray, S_x: np.ndarray) -> float:
    """``sum_t E_{N(mu_x,t, S_x,t)} KL(N(K x + k, C) || N(K^ x + k^, C^))`` in closed form."""
    H, nu, nx = K.shape
    total = 0.0
    for t in range(H):
        D = K[t] - K_prev[t]
        m = D @ mu_x[t] + k[t] - k_prev[t]
        Ci = Cinv_prev[t]
        quad = m @ (Ci @ m)
        spread = np.trace(D.T @ Ci @ D @ S_x[t])
        trace = np.trace(Ci @ C[t])
        total += trace - nu + logdet_C_prev[t] - logdet_C[t] + quad + spread
    return 0.5 * total


@kernel
def dual_evaluation(F: np.ndarray, c: np.ndarray, N: np.ndarray, mu_x: np.ndarray,
                    mu_u: np.ndarray, lx: np.ndarray, lu: np.ndarray, lxx: np.ndarray,
                    luu: np.ndarray, lux: np.ndarray, lx_T: np.ndarray, lxx_T: np.ndarray,
                    K_prev: np.ndarray, k_prev: np.ndarray, Cinv_prev: np.ndarray,
                    logdet_C_prev: np.ndarray, x0: np.ndarray, x0_cov: np.ndarray,
                    eta: float, entropy: float, K: np.ndarray, k: np.ndarray, C: np.ndarray,
                    mu: np.ndarray, S: np.ndarray) -> float:
    """One dual evaluation: the new controller into ``K, k, C``, its marginals into ``mu, S``.

    Returns the expected KL to the previous controller, ``inf`` if the backward pass
    fails (``Quu`` not positive definite) or the KL is not finite.
    """
    H = K.shape[0]
    logdet_C = np.empty(H)
    if not backward_pass(F, c, mu_x, mu_u, lx, lu, lxx, luu, lux, lx_T, lxx_T, K_prev,
                         k_prev, Cinv_prev, eta, entropy, K, k, C, logdet_C):
        return np.inf
    linear_marginals(F, c, N, K, k, C, x0, x0_cov, mu, S)
    kl = expected_kl(K, k, C, logdet_C, K_prev, k_prev, Cinv_prev, logdet_C_prev, mu, S)
    return kl if np.isfinite(kl) else np.inf


@entry(DYNAMICS_TYPE)
def propagate_cubature(dynamics: Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
                                          None],
                       params: np.ndarray, K: np.ndarray, k: np.ndarray, C: np.ndarray,
                       x0: np.ndarray, x0_cov: np.ndarray, noise: np.ndarray,
                       mu_x: np.ndarray, S_x: np.ndarray, mu_u: np.ndarray, S_u: np.ndarray,
                       F: np.ndarray, c: np.ndarray, N: np.ndarray, pts_all: np.ndarray
                       ) -> bool:
    """The cubature forward pass of :func:`i2c_ros.baselines.gps.propagate`, compiled.

    Per step: the joint ``N(mu_s, S_s)`` of ``[x; u]`` under ``(K, k, C)``, its ``2n``
    spherical-cubature points (method section 3, jitter ``JITTER I``) into ``pts_all[t]``
    through the compiled (input-clipping) dynamics, the statistical linearisation ``F_t =
    C_sy' S_s^-1``, ``c_t``, the residual ``P - F S_s F'`` clipped to PSD plus ``noise``
    into ``N_t``. False if a joint covariance is not positive definite.
    """
    H, nu, nx = K.shape
    n = nx + nu
    npt = 2 * n
    S_s = np.empty((n, n))
    mu_s = np.empty(n)
    low = np.zeros((n, n))
    y = np.empty((npt, nx))
    wm = np.empty(npt)
    wc = np.empty(npt)
    eye = np.eye(n)
    mu_x[0] = x0
    S_x[0] = x0_cov
    for t in range(H):
        Kt = K[t]
        mu_u[t] = Kt @ mu_x[t] + k[t]
        Sxu = S_x[t] @ Kt.T
        Su = Kt @ Sxu + C[t]
        S_u[t] = 0.5 * (Su + Su.T)
        mu_s[:nx] = mu_x[t]
        mu_s[nx:] = mu_u[t]
        S_s[:nx, :nx] = S_x[t]
        S_s[:nx, nx:] = Sxu
        S_s[nx:, :nx] = Sxu.T
        S_s[nx:, nx:] = S_u[t]
        pts = pts_all[t]
        if not cubature_points(mu_s, 0.5 * (S_s + S_s.T) + JITTER * eye, pts, wm, wc, low):
            return False
        dynamics(params, pts[:, :nx], pts[:, nx:], y)
        m = np.zeros(nx)
        for b in range(npt):
            m += y[b]
        m /= npt
        dy = y - m
        ds = pts - mu_s
        P = dy.T @ dy / npt
        C_sy = ds.T @ dy / npt
        Ft = np.linalg.solve(S_s + JITTER * eye, C_sy).T
        resid = P - Ft @ S_s @ Ft.T
        w, v = np.linalg.eigh(0.5 * (resid + resid.T))
        resid = (v * np.maximum(w, 0.0)) @ v.T
        Nt = resid + noise
        F[t] = Ft
        c[t] = m - Ft @ mu_s
        N[t] = 0.5 * (Nt + Nt.T)
        mu_x[t + 1] = m
        Sn = Ft @ S_s @ Ft.T + N[t]
        S_x[t + 1] = 0.5 * (Sn + Sn.T)
    return True


@entry(DYNAMICS_TYPE)
def closed_loop_rollout(dynamics: Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
                                           None],
                        params: np.ndarray, K: np.ndarray, k: np.ndarray, u_min: np.ndarray,
                        u_max: np.ndarray, x0: np.ndarray, xs: np.ndarray,
                        us: np.ndarray) -> None:
    """Noiseless rollout of ``u = clip(k_t + K_t x)`` from ``x0`` into ``xs, us``."""
    H, nu, nx = K.shape
    xs[0] = x0
    for t in range(H):
        u = K[t] @ xs[t] + k[t]
        for i in range(nu):
            us[t, i] = min(max(u[i], u_min[i]), u_max[i])
        dynamics(params, xs[t:t + 1], us[t:t + 1], xs[t + 1:t + 2])
