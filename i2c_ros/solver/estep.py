"""The E-step: Gaussian message passing over the joint state-action (method page section 2).

Forward filter, for ``t = 0..H-1`` with incoming state message ``N(m_x, S_x)``:
1. joint prior of the cell from the mode (:func:`joint_prior`);
2. cost update, a Kalman measurement update with ``z*`` (:func:`cost_update`);
3. dynamics prediction and smoother gain ``J = C_sx S_+^-1`` (:func:`predict`).
Terminal: the prediction of ``x_H`` is kept apart from its posterior (terminal-cost update
or covariance-control fusion). Backward: Rauch-Tung-Striebel (:func:`rts_step`).

The state of a solve lives in arrays over the horizon. The per-step arithmetic is in
small numba kernels; :func:`forward_backward_compiled` runs the whole pass compiled for
built-in models (``nogil``), :func:`forward_backward_plain` runs the same kernels from a
Python loop around user dynamics written in numpy.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numba import njit

from i2c_ros.inference.rules import make_points, moments, n_points
from i2c_ros.linalg import all_finite, cho_solve, cholesky, spd_solve, symmetrize
from i2c_ros.solver.covariance_control import fuse_target
from i2c_ros.tasks import compiled as models

FF = 0
FB = 1
EXPERT = 2
MODES = {'open_loop': FF, 'feedback': FB, 'expert': EXPERT}
GATE_CHI2 = 0
GATE_SOFT = 1
GATES = {'chi2': GATE_CHI2, 'soft': GATE_SOFT}
TERMINAL_COST = 0
TERMINAL_TARGET = 1

OK = 0
NOT_PD = 1
NOT_FINITE = 2


@dataclass
class Pass:
    """Buffers of one forward-backward pass over a horizon ``H`` (joint dimension ``n``)."""

    mf: np.ndarray      # (H, n)     filtered joint after the cost update
    Sf: np.ndarray      # (H, n, n)
    mpred: np.ndarray   # (H, nx)    prediction of x_{t+1}
    Spred: np.ndarray   # (H, nx, nx)
    gain: np.ndarray    # (H, n, nx) smoother gain J_t
    ms: np.ndarray      # (H, n)     smoothed (posterior) joint
    Ss: np.ndarray      # (H, n, n)
    mT: np.ndarray      # (nx,)      terminal posterior
    ST: np.ndarray      # (nx, nx)
    weight: np.ndarray  # (H,)       controller weight w of the joint prior

    @classmethod
    def empty(cls, H: int, nx: int, nu: int) -> Pass:
        """Uninitialised buffers."""
        n = nx + nu
        return cls(np.empty((H, n)), np.empty((H, n, n)), np.empty((H, nx)),
                   np.empty((H, nx, nx)), np.empty((H, n, nx)), np.empty((H, n)),
                   np.empty((H, n, n)), np.empty(nx), np.empty((nx, nx)), np.empty(H))


@njit(cache=True, nogil=True)
def joint_prior(mode: int, gate: int, thresh: float, mx: np.ndarray, Sx: np.ndarray,
                pm: np.ndarray, pS: np.ndarray, m_s: np.ndarray, S_s: np.ndarray) -> float:
    """Joint prior of a cell (method section 2, step 1); returns ``w`` (-1: not PD).

    ``(pm, pS)`` is the previous posterior joint of the cell (its input block is the
    open-loop input prior). FF: ``[m_x; mb_u]``, ``blkdiag(S_x, Sb_u)``. FB and expert:
    ``K = w Sb_ux Sb_x^-1``, ``m_u = mb_u + K (m_x - mb_x)``,
    ``S_u = Sb_u - K Sb_ux' + K S_x K'``, cross-covariance ``K S_x``; ``w = 1`` (FB), the
    chi-squared gate or the soft weight ``exp(-d'(Sb_x + S_x)^-1 d / 2)`` (expert).
    """
    nx = mx.shape[0]
    n = pm.shape[0]
    nu = n - nx
    for i in range(nx):
        m_s[i] = mx[i]
        for j in range(nx):
            S_s[i, j] = Sx[i, j]
    if mode == FF:
        for i in range(nx, n):
            m_s[i] = pm[i]
            for j in range(n):
                S_s[i, j] = pS[i, j] if j >= nx else 0.0
                S_s[j, i] = S_s[i, j]
        return 0.0
    sbx = np.ascontiguousarray(pS[:nx, :nx])
    sbux = np.ascontiguousarray(pS[nx:, :nx])
    kbt = np.empty((nx, nu))
    low = np.empty((nx, nx))
    if not cholesky(sbx, low):
        return -1.0
    cho_solve(low, np.ascontiguousarray(sbux.T), kbt)
    d = mx - pm[:nx]
    w = 1.0
    if mode == EXPERT:
        if gate == GATE_CHI2:
            y = np.empty((nx, 1))
            cho_solve(low, d.reshape(nx, 1), y)
            q = 0.0
            for i in range(nx):
                q += d[i] * y[i, 0]
            w = 1.0 if q <= thresh else 0.0
        else:
            y = np.empty((nx, 1))
            if not spd_solve(sbx + Sx, d.reshape(nx, 1), y):
                return -1.0
            q = 0.0
            for i in range(nx):
                q += d[i] * y[i, 0]
            w = math.exp(-0.5 * q)
    gain = w * kbt.T
    mu = pm[nx:] + gain @ d
    ksx = gain @ Sx
    su = pS[nx:, nx:] - gain @ sbux.T + ksx @ gain.T
    for i in range(nu):
        m_s[nx + i] = mu[i]
        for j in range(nu):
            S_s[nx + i, nx + j] = su[i, j]
        for j in range(nx):
            S_s[nx + i, j] = ksx[i, j]
            S_s[j, nx + i] = ksx[i, j]
    symmetrize(S_s)
    return w


@njit(cache=True, nogil=True)
def cost_update(m: np.ndarray, S: np.ndarray, mz: np.ndarray, Sz: np.ndarray,
                Csz: np.ndarray, zstar: np.ndarray, Fa: np.ndarray, m_out: np.ndarray,
                S_out: np.ndarray) -> bool:
    """Measurement update with the cost observation (method section 2, step 2).

    ``G = C_sz (S_z + Sigma_xi)^-1`` with precision ``Sigma_xi^-1 = alpha W = Fa Fa'``,
    computed as ``C_sz Fa (I + Fa' S_z Fa)^-1 Fa'`` so that a singular ``W`` is fine.
    """
    r = Fa.shape[1]
    cf = Csz @ Fa
    b = np.eye(r) + Fa.T @ Sz @ Fa
    low = np.empty((r, r))
    if not cholesky(b, low):
        return False
    x = np.empty((r, m.shape[0]))
    cho_solve(low, np.ascontiguousarray(cf.T), x)
    v = Fa.T @ (zstar - mz)
    m_out[:] = m + x.T @ v
    S_out[:, :] = S - cf @ x
    symmetrize(S_out)
    return True


@njit(cache=True, nogil=True)
def predict(my: np.ndarray, Syy: np.ndarray, Csy: np.ndarray, Seta: np.ndarray,
            m_p: np.ndarray, S_p: np.ndarray, gain: np.ndarray) -> bool:
    """``S_+ = P + Sigma_eta`` (symmetrised) and ``J = C_sx S_+^-1`` (method section 2, step 3)."""
    m_p[:] = my
    S_p[:, :] = Syy + Seta
    symmetrize(S_p)
    jt = np.empty((S_p.shape[0], Csy.shape[0]))
    if not spd_solve(S_p, np.ascontiguousarray(Csy.T), jt):
        return False
    gain[:, :] = jt.T
    return True


@njit(cache=True, nogil=True)
def rts_step(mf: np.ndarray, Sf: np.ndarray, gain: np.ndarray, mpred: np.ndarray,
             Spred: np.ndarray, mnext: np.ndarray, Snext: np.ndarray, ms: np.ndarray,
             Ss: np.ndarray) -> None:
    """RTS smoother step: ``mp_s = m_s' + J (mp_x - m_+)``, ``Sp_s = S_s' + J (Sp_x - S_+) J'``."""
    ms[:] = mf + gain @ (mnext - mpred)
    Ss[:, :] = Sf + gain @ (Snext - Spred) @ gain.T
    symmetrize(Ss)


@njit(cache=True, nogil=True)
def _eval_g(model: int, p: np.ndarray, nx: int, pts: np.ndarray, phi: np.ndarray,
            Z: np.ndarray) -> None:
    nphi = phi.shape[1]
    models.features(model, p, pts[:, :nx], phi)
    for b in range(pts.shape[0]):
        for i in range(nphi):
            Z[b, i] = phi[b, i]
        for i in range(pts.shape[1] - nx):
            Z[b, nphi + i] = pts[b, nx + i]


@njit(cache=True, nogil=True)
def forward_backward_compiled(
        model: int, p: np.ndarray, rule: int, prm: np.ndarray, mode: int, gate: int,
        thresh: float, x0: np.ndarray, S0: np.ndarray, prior_m: np.ndarray,
        prior_S: np.ndarray, Fa: np.ndarray, zstar: np.ndarray, FaT: np.ndarray,
        zTstar: np.ndarray, Seta: np.ndarray, terminal: int, target_m: np.ndarray,
        target_S: np.ndarray, beta: float, mf: np.ndarray, Sf: np.ndarray,
        mpred: np.ndarray, Spred: np.ndarray, gain: np.ndarray, ms: np.ndarray,
        Ss: np.ndarray, mT: np.ndarray, ST: np.ndarray, weight: np.ndarray) -> int:
    """One E-step on a built-in model, fully compiled; returns a status code."""
    H, n = prior_m.shape
    nx = x0.shape[0]
    nu = n - nx
    nphi = Fa.shape[0] - nu
    npt = n_points(rule, n)
    pts = np.empty((npt, n))
    wm = np.empty(npt)
    wc = np.empty(npt)
    phi = np.empty((npt, nphi))
    Z = np.empty((npt, nphi + nu))
    Y = np.empty((npt, nx))
    mz = np.empty(nphi + nu)
    Sz = np.empty((nphi + nu, nphi + nu))
    Csz = np.empty((n, nphi + nu))
    m_s = np.empty(n)
    S_s = np.empty((n, n))
    P = np.empty((nx, nx))
    Csx = np.empty((n, nx))
    mx = x0.copy()
    Sx = S0.copy()
    for t in range(H):
        w = joint_prior(mode, gate, thresh, mx, Sx, prior_m[t], prior_S[t], m_s, S_s)
        if w < 0.0:
            return NOT_PD
        weight[t] = w
        if not make_points(rule, m_s, S_s, prm, pts, wm, wc):
            return NOT_PD
        _eval_g(model, p, nx, pts, phi, Z)
        moments(rule, m_s, S_s, pts, Z, wm, wc, mz, Sz, Csz)
        if not cost_update(m_s, S_s, mz, Sz, Csz, zstar, Fa, mf[t], Sf[t]):
            return NOT_PD
        if not make_points(rule, mf[t], Sf[t], prm, pts, wm, wc):
            return NOT_PD
        models.dynamics(model, p, pts[:, :nx], pts[:, nx:], Y)
        moments(rule, mf[t], Sf[t], pts, Y, wm, wc, mpred[t], P, Csx)
        if not predict(mpred[t], P, Csx, Seta, mpred[t], Spred[t], gain[t]):
            return NOT_PD
        mx[:] = mpred[t]
        Sx[:, :] = Spred[t]
    if terminal == TERMINAL_TARGET:
        if not fuse_target(mx, Sx, target_m, target_S, beta, mT, ST):
            return NOT_PD
    else:
        nzt = FaT.shape[0]
        nptx = n_points(rule, nx)
        ptx = np.empty((nptx, nx))
        wmx = np.empty(nptx)
        wcx = np.empty(nptx)
        zt = np.empty((nptx, nzt))
        mzt = np.empty(nzt)
        szt = np.empty((nzt, nzt))
        czt = np.empty((nx, nzt))
        if not make_points(rule, mx, Sx, prm, ptx, wmx, wcx):
            return NOT_PD
        models.features(model, p, ptx, zt)
        moments(rule, mx, Sx, ptx, zt, wmx, wcx, mzt, szt, czt)
        if not cost_update(mx, Sx, mzt, szt, czt, zTstar, FaT, mT, ST):
            return NOT_PD
    mnext = mT.copy()
    Snext = ST.copy()
    for t in range(H - 1, -1, -1):
        rts_step(mf[t], Sf[t], gain[t], mpred[t], Spred[t], mnext, Snext, ms[t], Ss[t])
        mnext[:] = ms[t, :nx]
        Snext[:, :] = Ss[t, :nx, :nx]
    if not (all_finite(ms) and all_finite(Ss) and all_finite(mT) and all_finite(ST)):
        return NOT_FINITE
    return OK


Function = Callable[[np.ndarray], np.ndarray]


def forward_backward_plain(
        f: Callable[[np.ndarray, np.ndarray], np.ndarray], phi: Function, phi_T: Function,
        rule: int, prm: np.ndarray, mode: int, gate: int, thresh: float, x0: np.ndarray,
        S0: np.ndarray, prior_m: np.ndarray, prior_S: np.ndarray, Fa: np.ndarray,
        zstar: np.ndarray, FaT: np.ndarray, zTstar: np.ndarray, Seta: np.ndarray,
        terminal: int, target_m: np.ndarray, target_S: np.ndarray, beta: float,
        out: Pass) -> int:
    """One E-step around user numpy functions (the slower path); same kernels and result."""
    H, n = prior_m.shape
    nx = x0.shape[0]
    nz = Fa.shape[0]
    npt = n_points(rule, n)
    pts, wm, wc = np.empty((npt, n)), np.empty(npt), np.empty(npt)
    mz, Sz, Csz = np.empty(nz), np.empty((nz, nz)), np.empty((n, nz))
    m_s, S_s = np.empty(n), np.empty((n, n))
    P, Csx = np.empty((nx, nx)), np.empty((n, nx))
    mx, Sx = x0.copy(), S0.copy()
    for t in range(H):
        w = joint_prior(mode, gate, thresh, mx, Sx, prior_m[t], prior_S[t], m_s, S_s)
        if w < 0.0:
            return NOT_PD
        out.weight[t] = w
        if not make_points(rule, m_s, S_s, prm, pts, wm, wc):
            return NOT_PD
        Z = np.concatenate([phi(pts[:, :nx]), pts[:, nx:]], axis=1)
        moments(rule, m_s, S_s, pts, Z, wm, wc, mz, Sz, Csz)
        if not cost_update(m_s, S_s, mz, Sz, Csz, zstar, Fa, out.mf[t], out.Sf[t]):
            return NOT_PD
        if not make_points(rule, out.mf[t], out.Sf[t], prm, pts, wm, wc):
            return NOT_PD
        Y = np.ascontiguousarray(f(pts[:, :nx], pts[:, nx:]), dtype=float)
        moments(rule, out.mf[t], out.Sf[t], pts, Y, wm, wc, out.mpred[t], P, Csx)
        if not predict(out.mpred[t], P, Csx, Seta, out.mpred[t], out.Spred[t], out.gain[t]):
            return NOT_PD
        mx, Sx = out.mpred[t].copy(), out.Spred[t].copy()
    if terminal == TERMINAL_TARGET:
        if not fuse_target(mx, Sx, target_m, target_S, beta, out.mT, out.ST):
            return NOT_PD
    else:
        nzt = FaT.shape[0]
        nptx = n_points(rule, nx)
        ptx, wmx, wcx = np.empty((nptx, nx)), np.empty(nptx), np.empty(nptx)
        mzt, szt, czt = np.empty(nzt), np.empty((nzt, nzt)), np.empty((nx, nzt))
        if not make_points(rule, mx, Sx, prm, ptx, wmx, wcx):
            return NOT_PD
        zt = np.ascontiguousarray(phi_T(ptx), dtype=float)
        moments(rule, mx, Sx, ptx, zt, wmx, wcx, mzt, szt, czt)
        if not cost_update(mx, Sx, mzt, szt, czt, zTstar, FaT, out.mT, out.ST):
            return NOT_PD
    mnext, Snext = out.mT.copy(), out.ST.copy()
    for t in range(H - 1, -1, -1):
        rts_step(out.mf[t], out.Sf[t], out.gain[t], out.mpred[t], out.Spred[t], mnext,
                 Snext, out.ms[t], out.Ss[t])
        mnext, Snext = out.ms[t, :nx].copy(), out.Ss[t, :nx, :nx].copy()
    finite = all(np.all(np.isfinite(a)) for a in (out.ms, out.Ss, out.mT, out.ST))
    return OK if finite else NOT_FINITE
