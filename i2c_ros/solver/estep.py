"""The E-step: Gaussian message passing over the joint state-action (method page section 2).

Forward filter, for ``t = 0..H-1`` with incoming state message ``N(m_x, S_x)``:
1. joint prior of the cell from the mode (:func:`joint_prior`);
2. cost update, a Kalman measurement update with ``z*`` (:func:`cost_update`);
3. dynamics prediction and smoother gain ``J = C_sx S_+^-1`` (:func:`predict`).
Terminal: the prediction of ``x_H`` is kept apart from its posterior (terminal-cost update
or covariance-control fusion). Backward: Rauch-Tung-Striebel (:func:`rts_step`) from the
terminal posterior; ``TERMINAL_COST_UNSMOOTHED`` starts it from the prediction instead, as
the research code's quadrature path does (method section 2, step 4), for ablations only.

The state of a solve lives in arrays over the horizon. The per-step arithmetic is in
small numba kernels that write into the caller's buffers and take their temporaries from
a work array (:func:`workspace`), so a pass allocates nothing per step.
:func:`forward_backward_compiled` runs the whole pass compiled for built-in models
(``nogil``; :func:`forward_sweep`, the terminal update, :func:`backward_sweep`) and,
fused into its backward sweep, the expected cost of the M-step (method section 5);
:func:`em_compiled` runs whole EM iterations without returning to Python, its temporaries
allocated once (:func:`scratch`). :func:`forward_backward_plain` runs the same kernels
from a Python loop around user dynamics written in numpy. :func:`controller` reads the
policy out of the posterior. Kernels that allocate nothing are compiled without numba's
reference counting (:func:`i2c_ros.jit.leaf`).
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from i2c_ros.inference.rules import fill_points, moments, n_points
from i2c_ros.jit import kernel, leaf
from i2c_ros.linalg import (
    all_finite,
    cho_solve_right,
    cholesky,
    symmetrize,
    whitened_norm2,
)
from i2c_ros.solver.covariance_control import fuse_target
from i2c_ros.solver.mstep import alpha_update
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
TERMINAL_COST_UNSMOOTHED = 2

OK = 0
NOT_PD = 1
NOT_FINITE = 2

WORK_SLOTS = 6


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


@kernel
def workspace(n: int, nz: int, nzt: int) -> np.ndarray:
    """Scratch of the per-step kernels: ``WORK_SLOTS`` square slots of the largest size."""
    d = max(n, nz, nzt, 1)
    return np.empty((WORK_SLOTS, d, d))


@leaf
def joint_prior(mode: int, gate: int, thresh: float, mx: np.ndarray, Sx: np.ndarray,
                pm: np.ndarray, pS: np.ndarray, m_s: np.ndarray, S_s: np.ndarray,
                work: np.ndarray) -> float:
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
    low = work[0, :nx, :nx]
    if not cholesky(pS[:nx, :nx], low):
        return -1.0
    gain = work[1, :nu, :nx]
    cho_solve_right(low, pS[nx:, :nx], gain)
    d = work[2, 0, :nx]
    y = work[2, 1, :nx]
    for i in range(nx):
        d[i] = mx[i] - pm[i]
    w = 1.0
    if mode == EXPERT:
        if gate == GATE_CHI2:
            w = 1.0 if whitened_norm2(low, d, y) <= thresh else 0.0
        else:
            a = work[3, :nx, :nx]
            for i in range(nx):
                for j in range(nx):
                    a[i, j] = pS[i, j] + Sx[i, j]
            low2 = work[4, :nx, :nx]
            if not cholesky(a, low2):
                return -1.0
            w = math.exp(-0.5 * whitened_norm2(low2, d, y))
    ksx = work[3, :nu, :nx]
    for i in range(nu):
        for j in range(nx):
            gain[i, j] *= w
    for i in range(nu):
        s = pm[nx + i]
        for j in range(nx):
            s += gain[i, j] * d[j]
        m_s[nx + i] = s
        for j in range(nx):
            s = 0.0
            for k in range(nx):
                s += gain[i, k] * Sx[k, j]
            ksx[i, j] = s
    for i in range(nu):
        for j in range(nu):
            s = 0.0
            for k in range(nx):
                s += ksx[i, k] * gain[j, k] - gain[i, k] * pS[nx + j, k]
            S_s[nx + i, nx + j] = pS[nx + i, nx + j] + s
        for j in range(nx):
            S_s[nx + i, j] = ksx[i, j]
            S_s[j, nx + i] = ksx[i, j]
    symmetrize(S_s)
    return w


@leaf
def selection(F: np.ndarray, sel: np.ndarray) -> None:
    """``sel[c]``: the row of the only nonzero of column ``c`` of ``F``, or all ``-1``.

    The square-root factor of a diagonal weight (every built-in task) is such a scaled
    selection; :func:`cost_update` then skips the products with its zeros.
    """
    nz, r = F.shape
    for c in range(r):
        sel[c] = -1
        count = 0
        for k in range(nz):
            if F[k, c] != 0.0:
                sel[c] = k
                count += 1
        if count != 1:
            for j in range(r):
                sel[j] = -1
            return


@leaf
def cost_update(m: np.ndarray, S: np.ndarray, mz: np.ndarray, Sz: np.ndarray,
                Csz: np.ndarray, zstar: np.ndarray, Fa: np.ndarray, sel: np.ndarray,
                m_out: np.ndarray, S_out: np.ndarray, work: np.ndarray) -> bool:
    """Measurement update with the cost observation (method section 2, step 2).

    ``G = C_sz (S_z + Sigma_xi)^-1`` with precision ``Sigma_xi^-1 = alpha W = Fa Fa'``,
    computed as ``C_sz Fa (I + Fa' S_z Fa)^-1 Fa'`` so that a singular ``W`` is fine.
    ``sel`` from :func:`selection`: when ``Fa`` is a scaled selection, the products with
    ``Fa`` only touch its nonzeros (the same numbers as the dense products).
    """
    n = m.shape[0]
    nz, r = Fa.shape
    cf = work[0, :n, :r]
    b = work[2, :r, :r]
    low = work[3, :r, :r]
    xt = work[4, :n, :r]
    v = work[5, 0, :r]
    if r > 0 and sel[0] >= 0:
        for c in range(r):
            kc = sel[c]
            fc = Fa[kc, c]
            for i in range(n):
                cf[i, c] = Csz[i, kc] * fc
            for a in range(c + 1):
                ka = sel[a]
                val = (1.0 if a == c else 0.0) + Fa[ka, a] * (Sz[ka, kc] * fc)
                b[a, c] = val
                b[c, a] = val
            v[c] = fc * (zstar[kc] - mz[kc])
    else:
        szf = work[1, :nz, :r]
        for i in range(n):
            for c in range(r):
                s = 0.0
                for k in range(nz):
                    s += Csz[i, k] * Fa[k, c]
                cf[i, c] = s
        for i in range(nz):
            for c in range(r):
                s = 0.0
                for k in range(nz):
                    s += Sz[i, k] * Fa[k, c]
                szf[i, c] = s
        for a in range(r):
            for c in range(a, r):
                s = 1.0 if a == c else 0.0
                for k in range(nz):
                    s += Fa[k, a] * szf[k, c]
                b[a, c] = s
                b[c, a] = s
        for c in range(r):
            s = 0.0
            for k in range(nz):
                s += Fa[k, c] * (zstar[k] - mz[k])
            v[c] = s
    if not cholesky(b, low):
        return False
    cho_solve_right(low, cf, xt)
    for i in range(n):
        s = m[i]
        for c in range(r):
            s += xt[i, c] * v[c]
        m_out[i] = s
    for i in range(n):
        for j in range(i, n):
            s = 0.0
            for c in range(r):
                s += xt[i, c] * cf[j, c] + xt[j, c] * cf[i, c]
            val = 0.5 * ((S[i, j] + S[j, i]) - s)
            S_out[i, j] = val
            S_out[j, i] = val
    return True


@leaf
def predict(my: np.ndarray, Syy: np.ndarray, Csy: np.ndarray, Seta: np.ndarray,
            m_p: np.ndarray, S_p: np.ndarray, gain: np.ndarray, work: np.ndarray) -> bool:
    """``S_+ = P + Sigma_eta`` (symmetrised) and ``J = C_sx S_+^-1`` (method section 2, step 3)."""
    nx = my.shape[0]
    for i in range(nx):
        m_p[i] = my[i]
    for i in range(nx):
        for j in range(i, nx):
            v = 0.5 * ((Syy[i, j] + Seta[i, j]) + (Syy[j, i] + Seta[j, i]))
            S_p[i, j] = v
            S_p[j, i] = v
    low = work[0, :nx, :nx]
    if not cholesky(S_p, low):
        return False
    cho_solve_right(low, Csy, gain)
    return True


@leaf
def rts_step(mf: np.ndarray, Sf: np.ndarray, gain: np.ndarray, mpred: np.ndarray,
             Spred: np.ndarray, mnext: np.ndarray, Snext: np.ndarray, ms: np.ndarray,
             Ss: np.ndarray, work: np.ndarray) -> None:
    """RTS smoother step: ``mp_s = m_s' + J (mp_x - m_+)``, ``Sp_s = S_s' + J (Sp_x - S_+) J'``."""
    n, nx = gain.shape
    dm = work[0, 0, :nx]
    D = work[1, :nx, :nx]
    T = work[2, :n, :nx]
    for i in range(nx):
        dm[i] = mnext[i] - mpred[i]
        for j in range(nx):
            D[i, j] = Snext[i, j] - Spred[i, j]
    for i in range(n):
        s = 0.0
        for k in range(nx):
            s += gain[i, k] * dm[k]
        ms[i] = mf[i] + s
        for j in range(nx):
            s = 0.0
            for k in range(nx):
                s += gain[i, k] * D[k, j]
            T[i, j] = s
    for i in range(n):
        for j in range(i, n):
            s = 0.0
            for k in range(nx):
                s += T[i, k] * gain[j, k]
            val = 0.5 * (Sf[i, j] + Sf[j, i]) + s
            Ss[i, j] = val
            Ss[j, i] = val


@leaf
def expected_quadratic_of(mz: np.ndarray, Sz: np.ndarray, W: np.ndarray,
                          zstar: np.ndarray) -> float:
    """``tr(W E[(z - z*)(z - z*)'])`` from the moments ``(mz, Sz)`` of ``z`` (section 5)."""
    nz = mz.shape[0]
    total = 0.0
    for i in range(nz):
        ei = mz[i] - zstar[i]
        for j in range(nz):
            total += W[i, j] * (ei * (mz[j] - zstar[j]) + Sz[j, i])
    return total


@leaf
def _eval_g(model: int, p: np.ndarray, nx: int, pts: np.ndarray, Z: np.ndarray) -> None:
    """``Z = [phi(x); u]`` of a built-in model at joint points ``pts``."""
    nphi = Z.shape[1] - (pts.shape[1] - nx)
    models.features(model, p, pts[:, :nx], Z[:, :nphi])
    for b in range(pts.shape[0]):
        for i in range(pts.shape[1] - nx):
            Z[b, nphi + i] = pts[b, nx + i]


@kernel
def scratch(rule: int, H: int, nx: int, n: int, nz: int, nzt: int, r: int,
            rt: int) -> tuple:
    """Every temporary of a compiled pass, allocated once per solve (see :func:`e_step`).

    ``(work, pts, wm, wc, Z, Y, mz, Sz, Csz, m_s, S_s, P, Csx, cells, ptx, zt, mzt, szt,
    czt, sel, selt)``: joint points and weights, feature and dynamics values at them,
    their moments, the joint prior, per-cell expected costs, the terminal point set and
    moments, and the :func:`selection` patterns of the running and terminal factors.
    """
    npt = n_points(rule, n)
    nptx = n_points(rule, nx)
    return (workspace(n, nz, nzt), np.empty((npt, n)), np.empty(npt), np.empty(npt),
            np.empty((npt, nz)), np.empty((npt, nx)), np.empty(nz), np.empty((nz, nz)),
            np.empty((n, nz)), np.empty(n), np.empty((n, n)), np.empty((nx, nx)),
            np.empty((n, nx)), np.empty(H), np.empty((nptx, nx)), np.empty((nptx, nzt)),
            np.empty(nzt), np.empty((nzt, nzt)), np.empty((nx, nzt)), np.empty(r, np.int64),
            np.empty(rt, np.int64))


@leaf
def forward_sweep(model: int, p: np.ndarray, rule: int, prm: np.ndarray, mode: int,
                  gate: int, thresh: float, x0: np.ndarray, S0: np.ndarray,
                  prior_m: np.ndarray, prior_S: np.ndarray, Fa: np.ndarray,
                  zstar: np.ndarray, Seta: np.ndarray, mf: np.ndarray, Sf: np.ndarray,
                  mpred: np.ndarray, Spred: np.ndarray, gain: np.ndarray,
                  weight: np.ndarray, scr: tuple) -> int:
    """Forward filter over the cells (method section 2, steps 1-3) of a built-in model."""
    (work, pts, wm, wc, Z, Y, mz, Sz, Csz, m_s, S_s, P, Csx, _, _, _, _, _, _, sel,
     _) = scr
    H, n = prior_m.shape
    nx = x0.shape[0]
    low = work[0, :n, :n]
    mx = x0
    Sx = S0
    for t in range(H):
        w = joint_prior(mode, gate, thresh, mx, Sx, prior_m[t], prior_S[t], m_s, S_s, work)
        if w < 0.0:
            return NOT_PD
        weight[t] = w
        if not fill_points(rule, m_s, S_s, prm, pts, wm, wc, low):
            return NOT_PD
        _eval_g(model, p, nx, pts, Z)
        moments(rule, m_s, S_s, pts, Z, wm, wc, mz, Sz, Csz)
        if not cost_update(m_s, S_s, mz, Sz, Csz, zstar, Fa, sel, mf[t], Sf[t], work):
            return NOT_PD
        if not fill_points(rule, mf[t], Sf[t], prm, pts, wm, wc, low):
            return NOT_PD
        models.dynamics(model, p, pts[:, :nx], pts[:, nx:], Y)
        moments(rule, mf[t], Sf[t], pts, Y, wm, wc, mpred[t], P, Csx)
        if not predict(mpred[t], P, Csx, Seta, mpred[t], Spred[t], gain[t], work):
            return NOT_PD
        mx = mpred[t]
        Sx = Spred[t]
    return OK


@leaf
def terminal_update(model: int, p: np.ndarray, rule: int, prm: np.ndarray,
                    mx: np.ndarray, Sx: np.ndarray, FaT: np.ndarray, zTstar: np.ndarray,
                    mT: np.ndarray, ST: np.ndarray, scr: tuple) -> bool:
    """Terminal-cost update of the prediction of ``x_H`` (method section 2, step 4)."""
    work, _, wm, wc, _, _, _, _, _, _, _, _, _, _, ptx, zt, mzt, szt, czt, _, selt = scr
    nx = mx.shape[0]
    if not fill_points(rule, mx, Sx, prm, ptx, wm, wc, work[0, :nx, :nx]):
        return False
    models.features(model, p, ptx, zt)
    moments(rule, mx, Sx, ptx, zt, wm, wc, mzt, szt, czt)
    return cost_update(mx, Sx, mzt, szt, czt, zTstar, FaT, selt, mT, ST, work)


@leaf
def backward_sweep(model: int, p: np.ndarray, rule: int, prm: np.ndarray, zstar: np.ndarray,
                   zTstar: np.ndarray, W: np.ndarray, Qf: np.ndarray, mf: np.ndarray,
                   Sf: np.ndarray, mpred: np.ndarray, Spred: np.ndarray, gain: np.ndarray,
                   ms: np.ndarray, Ss: np.ndarray, mT: np.ndarray, ST: np.ndarray,
                   m0: np.ndarray, S0: np.ndarray, cost: np.ndarray, scr: tuple) -> None:
    """RTS smoother from ``N(m0, S0)``, fused with the M-step's expected cost.

    ``N(m0, S0)`` is the terminal posterior ``N(mT, ST)`` (or, for the unsmoothed
    ablation, the prediction). ``cost = [running, terminal]`` under the posterior
    (method section 5, the terminal term under ``N(mT, ST)``), NaN when a posterior
    covariance is not positive definite; the terminal term only if ``Qf`` is not empty.
    """
    (work, pts, wm, wc, Z, _, mz, Sz, Csz, _, _, _, _, cells, ptx, zt, mzt, szt, czt, _,
     _) = scr
    H, n = ms.shape
    nx = mT.shape[0]
    low = work[0, :n, :n]
    ok = True
    for t in range(H - 1, -1, -1):
        if t == H - 1:
            rts_step(mf[t], Sf[t], gain[t], mpred[t], Spred[t], m0, S0, ms[t], Ss[t], work)
        else:
            rts_step(mf[t], Sf[t], gain[t], mpred[t], Spred[t], ms[t + 1, :nx],
                     Ss[t + 1, :nx, :nx], ms[t], Ss[t], work)
        if fill_points(rule, ms[t], Ss[t], prm, pts, wm, wc, low):
            _eval_g(model, p, nx, pts, Z)
            moments(rule, ms[t], Ss[t], pts, Z, wm, wc, mz, Sz, Csz)
            cells[t] = expected_quadratic_of(mz, Sz, W, zstar)
        else:
            ok = False
    running = 0.0
    for t in range(H):
        running += cells[t]
    terminal = 0.0
    if Qf.shape[0] > 0:
        if fill_points(rule, mT, ST, prm, ptx, wm, wc, work[0, :nx, :nx]):
            models.features(model, p, ptx, zt)
            moments(rule, mT, ST, ptx, zt, wm, wc, mzt, szt, czt)
            terminal = expected_quadratic_of(mzt, szt, Qf, zTstar)
        else:
            ok = False
    cost[0] = running if ok else np.nan
    cost[1] = terminal if ok else np.nan


@kernel
def e_step(model: int, p: np.ndarray, rule: int, prm: np.ndarray, mode: int, gate: int,
           thresh: float, x0: np.ndarray, S0: np.ndarray, prior_m: np.ndarray,
           prior_S: np.ndarray, Fa: np.ndarray, zstar: np.ndarray, FaT: np.ndarray,
           zTstar: np.ndarray, Seta: np.ndarray, terminal: int, target_m: np.ndarray,
           target_S: np.ndarray, beta: float, W: np.ndarray, Qf: np.ndarray,
           mf: np.ndarray, Sf: np.ndarray, mpred: np.ndarray, Spred: np.ndarray,
           gain: np.ndarray, ms: np.ndarray, Ss: np.ndarray, mT: np.ndarray, ST: np.ndarray,
           weight: np.ndarray, cost: np.ndarray, scr: tuple) -> int:
    """One compiled E-step with the fused expected cost, temporaries from :func:`scratch`.

    The prior may be the posterior buffers themselves (``prior_m is ms``): the forward
    sweep has read it before the backward sweep overwrites it.
    """
    selection(Fa, scr[19])
    selection(FaT, scr[20])
    status = forward_sweep(model, p, rule, prm, mode, gate, thresh, x0, S0, prior_m, prior_S,
                           Fa, zstar, Seta, mf, Sf, mpred, Spred, gain, weight, scr)
    if status != OK:
        return status
    last = prior_m.shape[0] - 1
    if terminal == TERMINAL_TARGET:
        if not fuse_target(mpred[last], Spred[last], target_m, target_S, beta, mT, ST):
            return NOT_PD
    elif not terminal_update(model, p, rule, prm, mpred[last], Spred[last], FaT, zTstar, mT,
                             ST, scr):
        return NOT_PD
    m_start, S_start = mT, ST
    if terminal == TERMINAL_COST_UNSMOOTHED:
        m_start, S_start = mpred[last], Spred[last]
    backward_sweep(model, p, rule, prm, zstar, zTstar, W, Qf, mf, Sf, mpred, Spred, gain, ms,
                   Ss, mT, ST, m_start, S_start, cost, scr)
    if not (all_finite(ms) and all_finite(Ss) and all_finite(mT) and all_finite(ST)):
        return NOT_FINITE
    return OK


@kernel
def forward_backward_compiled(
        model: int, p: np.ndarray, rule: int, prm: np.ndarray, mode: int, gate: int,
        thresh: float, x0: np.ndarray, S0: np.ndarray, prior_m: np.ndarray,
        prior_S: np.ndarray, Fa: np.ndarray, zstar: np.ndarray, FaT: np.ndarray,
        zTstar: np.ndarray, Seta: np.ndarray, terminal: int, target_m: np.ndarray,
        target_S: np.ndarray, beta: float, W: np.ndarray, Qf: np.ndarray, mf: np.ndarray,
        Sf: np.ndarray, mpred: np.ndarray, Spred: np.ndarray, gain: np.ndarray,
        ms: np.ndarray, Ss: np.ndarray, mT: np.ndarray, ST: np.ndarray, weight: np.ndarray,
        cost: np.ndarray) -> int:
    """One E-step on a built-in model, fully compiled; returns a status code.

    Fused into the backward sweep: the expected running cost under each cell's
    posterior with weights ``W`` and, when ``Qf`` is not empty, the expected terminal
    cost (method section 5), into ``cost = [running, terminal]`` (NaN when a posterior
    covariance is not positive definite).
    """
    H, n = prior_m.shape
    scr = scratch(rule, H, x0.shape[0], n, Fa.shape[0], FaT.shape[0], Fa.shape[1],
                  FaT.shape[1])
    return e_step(model, p, rule, prm, mode, gate, thresh, x0, S0, prior_m, prior_S, Fa,
                  zstar, FaT, zTstar, Seta, terminal, target_m, target_S, beta, W, Qf, mf, Sf,
                  mpred, Spred, gain, ms, Ss, mT, ST, weight, cost, scr)


@kernel
def em_compiled(
        model: int, p: np.ndarray, rule: int, prm: np.ndarray, mode: int, gate: int,
        thresh: float, x0: np.ndarray, S0: np.ndarray, F: np.ndarray, zstar: np.ndarray,
        FT: np.ndarray, zTstar: np.ndarray, Seta: np.ndarray, terminal: int,
        target_m: np.ndarray, target_S: np.ndarray, betas: np.ndarray, W: np.ndarray,
        Qf: np.ndarray, alpha: float, adaptive: bool, damping: float, alpha_max: float,
        n_obs: int, mf: np.ndarray, Sf: np.ndarray, mpred: np.ndarray, Spred: np.ndarray,
        gain: np.ndarray, ms: np.ndarray, Ss: np.ndarray, mT: np.ndarray, ST: np.ndarray,
        weight: np.ndarray, alphas: np.ndarray, costs: np.ndarray) -> tuple[int, int]:
    """``len(betas)`` EM iterations (method sections 2 and 5) without leaving compiled code.

    On entry ``(ms, Ss)`` hold the prior joint of the first iteration; each E-step's
    posterior becomes the next prior in place. ``F``, ``FT``: square-root factors of the
    running and terminal weights (``Fa = sqrt(alpha) F``); ``betas``: the covariance-control
    temperature of each iteration. Writes ``alphas`` (the alpha of each iteration, then
    the final one) and ``costs`` (expected cost under each posterior). Returns
    ``(status, iteration)``: ``(OK, len(betas))`` or the failing status and 1-based
    iteration.
    """
    iterations = betas.shape[0]
    H, n = ms.shape
    Fa = np.empty_like(F)
    FaT = np.empty_like(FT)
    cost = np.empty(2)
    scr = scratch(rule, H, x0.shape[0], n, F.shape[0], FT.shape[0], F.shape[1], FT.shape[1])
    for it in range(iterations):
        r = math.sqrt(alpha)
        for i in range(F.shape[0]):
            for j in range(F.shape[1]):
                Fa[i, j] = r * F[i, j]
        for i in range(FT.shape[0]):
            for j in range(FT.shape[1]):
                FaT[i, j] = r * FT[i, j]
        status = e_step(model, p, rule, prm, mode, gate, thresh, x0, S0, ms, Ss, Fa, zstar,
                        FaT, zTstar, Seta, terminal, target_m, target_S, betas[it], W, Qf, mf,
                        Sf, mpred, Spred, gain, ms, Ss, mT, ST, weight, cost, scr)
        if status != OK:
            return status, it + 1
        alphas[it] = alpha
        costs[it] = cost[0] + cost[1]
        if adaptive:
            alpha = min(alpha_update(alpha, costs[it], n_obs, damping), max(alpha_max, alpha))
    alphas[iterations] = alpha
    return OK, iterations


@kernel
def controller(ms: np.ndarray, Ss: np.ndarray, nx: int, K: np.ndarray, k: np.ndarray,
               Sigma: np.ndarray, Sx_inv: np.ndarray) -> bool:
    """The conditional ``p(u | x)`` of every posterior cell (method section 2, "Controller").

    ``K_t = Sp_ux Sp_x^-1``, ``k_t = mp_u - K_t mp_x``, ``Sigma_t = Sp_u - K_t Sp_ux'``
    (symmetrised) and ``Sp_x^-1`` for the expert gate; False if an ``Sp_x`` is not PD.
    """
    H, n = ms.shape
    nu = n - nx
    low = np.empty((nx, nx))
    eye = np.zeros((nx, nx))
    for i in range(nx):
        eye[i, i] = 1.0
    for t in range(H):
        if not cholesky(Ss[t, :nx, :nx], low):
            return False
        cho_solve_right(low, Ss[t, nx:, :nx], K[t])
        cho_solve_right(low, eye, Sx_inv[t])
        for i in range(nu):
            s = 0.0
            for j in range(nx):
                s += K[t, i, j] * ms[t, j]
            k[t, i] = ms[t, nx + i] - s
        for i in range(nu):
            for j in range(i, nu):
                a = 0.0
                b = 0.0
                for c in range(nx):
                    a += K[t, i, c] * Ss[t, nx + j, c]
                    b += K[t, j, c] * Ss[t, nx + i, c]
                v = 0.5 * ((Ss[t, nx + i, nx + j] - a) + (Ss[t, nx + j, nx + i] - b))
                Sigma[t, i, j] = v
                Sigma[t, j, i] = v
    return True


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
    work = workspace(n, nz, FaT.shape[0])
    low = work[0, :n, :n]
    sel, selt = np.empty(Fa.shape[1], np.int64), np.empty(FaT.shape[1], np.int64)
    selection(Fa, sel)
    selection(FaT, selt)
    npt = n_points(rule, n)
    pts, wm, wc = np.empty((npt, n)), np.empty(npt), np.empty(npt)
    mz, Sz, Csz = np.empty(nz), np.empty((nz, nz)), np.empty((n, nz))
    m_s, S_s = np.empty(n), np.empty((n, n))
    P, Csx = np.empty((nx, nx)), np.empty((n, nx))
    mx, Sx = x0, S0
    for t in range(H):
        w = joint_prior(mode, gate, thresh, mx, Sx, prior_m[t], prior_S[t], m_s, S_s, work)
        if w < 0.0:
            return NOT_PD
        out.weight[t] = w
        if not fill_points(rule, m_s, S_s, prm, pts, wm, wc, low):
            return NOT_PD
        Z = np.concatenate([phi(pts[:, :nx]), pts[:, nx:]], axis=1)
        moments(rule, m_s, S_s, pts, Z, wm, wc, mz, Sz, Csz)
        if not cost_update(m_s, S_s, mz, Sz, Csz, zstar, Fa, sel, out.mf[t], out.Sf[t],
                           work):
            return NOT_PD
        if not fill_points(rule, out.mf[t], out.Sf[t], prm, pts, wm, wc, low):
            return NOT_PD
        Y = np.ascontiguousarray(f(pts[:, :nx], pts[:, nx:]), dtype=float)
        moments(rule, out.mf[t], out.Sf[t], pts, Y, wm, wc, out.mpred[t], P, Csx)
        if not predict(out.mpred[t], P, Csx, Seta, out.mpred[t], out.Spred[t], out.gain[t],
                       work):
            return NOT_PD
        mx, Sx = out.mpred[t], out.Spred[t]
    if terminal == TERMINAL_TARGET:
        if not fuse_target(mx, Sx, target_m, target_S, beta, out.mT, out.ST):
            return NOT_PD
    else:
        nzt = FaT.shape[0]
        nptx = n_points(rule, nx)
        ptx, wmx, wcx = np.empty((nptx, nx)), np.empty(nptx), np.empty(nptx)
        mzt, szt, czt = np.empty(nzt), np.empty((nzt, nzt)), np.empty((nx, nzt))
        if not fill_points(rule, mx, Sx, prm, ptx, wmx, wcx, work[0, :nx, :nx]):
            return NOT_PD
        zt = np.ascontiguousarray(phi_T(ptx), dtype=float)
        moments(rule, mx, Sx, ptx, zt, wmx, wcx, mzt, szt, czt)
        if not cost_update(mx, Sx, mzt, szt, czt, zTstar, FaT, selt, out.mT, out.ST,
                           work):
            return NOT_PD
    mnext, Snext = out.mT, out.ST
    if terminal == TERMINAL_COST_UNSMOOTHED:
        mnext, Snext = out.mpred[H - 1], out.Spred[H - 1]
    for t in range(H - 1, -1, -1):
        rts_step(out.mf[t], out.Sf[t], out.gain[t], out.mpred[t], out.Spred[t], mnext,
                 Snext, out.ms[t], out.Ss[t], work)
        mnext, Snext = out.ms[t, :nx], out.Ss[t, :nx, :nx]
    finite = all(np.all(np.isfinite(a)) for a in (out.ms, out.Ss, out.mT, out.ST))
    return OK if finite else NOT_FINITE
