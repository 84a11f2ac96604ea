"""The per-cell steps of the E-step's message passing (method section 2).

For cell ``t`` with incoming state message ``N(m_x, S_x)``: the joint prior of the mode
(:func:`joint_prior`, step 1), the cost as a Kalman measurement update
(:func:`cost_update`, step 2), the dynamics prediction with the smoother gain
(:func:`predict`, step 3) and, backwards, the Rauch-Tung-Striebel step (:func:`rts_step`);
:func:`expected_quadratic_of` is the M-step's per-cell expected cost (section 5).
Each kernel writes into the caller's buffers and takes its temporaries from a work array
(:func:`workspace`), so a pass allocates nothing per step; kernels that allocate nothing
are compiled without numba's reference counting (:func:`i2c_ros.numerics.jit.leaf`).
"""
from __future__ import annotations

import math

import numpy as np

from i2c_ros.numerics.jit import kernel, leaf
from i2c_ros.numerics.linalg import (
    cholesky,
    floored_cholesky,
    lower_solve_rows,
    matrix,
    mul_abt,
    symmetrize,
    upper_solve_rows,
    whitened_norm2,
)
from i2c_ros.solver.constants import EXPERT, FF, GATE_CHI2

WORK_SLOTS = 6
PREDICTION_CONDITION = 1e-13
"""Smallest inverse condition number (and smallest variance relative to the mean) of a
state covariance that :func:`predict` and :func:`joint_prior` accept without a floor."""


@kernel
def workspace(n: int, nz: int, nzt: int) -> np.ndarray:
    """Scratch of the per-step kernels: ``WORK_SLOTS`` flat slots of the largest square.

    A kernel takes C-contiguous matrices over them (:func:`i2c_ros.numerics.linalg.matrix`).
    """
    d = max(n, nz, nzt, 2)
    return np.empty((WORK_SLOTS, d * d))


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
    ``K`` is kept transposed (``kt = K'``) so that its solves run along rows. A ``Sb_x``
    that is numerically singular, or that has a coordinate the model made deterministic
    (a velocity held at its bound: ``Sb_ux`` and ``Sb_x`` there are both rounding, and so
    would ``K`` be), gets a floor in place as :func:`predict`'s ``S_+`` does
    (:func:`~i2c_ros.numerics.linalg.floored_cholesky` at :data:`PREDICTION_CONDITION`).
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
    low = matrix(work, 0, nx, nx)
    if not floored_cholesky(pS[:nx, :nx], low, PREDICTION_CONDITION, work[2, :2 * nx]):
        return -1.0
    kt = matrix(work, 1, nx, nu)
    for i in range(nx):
        for j in range(nu):
            kt[i, j] = pS[nx + j, i]
    lower_solve_rows(low, kt)
    upper_solve_rows(low, kt)
    d = work[2, :nx]
    y = work[2, nx:2 * nx]
    for i in range(nx):
        d[i] = mx[i] - pm[i]
    w = 1.0
    if mode == EXPERT:
        if gate == GATE_CHI2:
            w = 1.0 if whitened_norm2(low, d, y) <= thresh else 0.0
        else:
            a = matrix(work, 3, nx, nx)
            for i in range(nx):
                for j in range(nx):
                    a[i, j] = pS[i, j] + Sx[i, j]
            low2 = matrix(work, 4, nx, nx)
            if not floored_cholesky(a, low2):
                return -1.0
            w = math.exp(-0.5 * whitened_norm2(low2, d, y))
    for i in range(nx):
        for j in range(nu):
            kt[i, j] *= w
    ksx = matrix(work, 3, nu, nx)
    for i in range(nu):
        s = pm[nx + i]
        for j in range(nx):
            s += kt[j, i] * d[j]
        m_s[nx + i] = s
    mul_abt(kt.T, Sx.T, ksx, False)
    for i in range(nu):
        for j in range(nu):
            s = 0.0
            for k in range(nx):
                s += ksx[i, k] * kt[k, j] - kt[k, i] * pS[nx + j, k]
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
    With ``I + Fa' S_z Fa = L L'`` and ``Y = C_sz Fa L^-T``: ``m' = m + Y L^-1 v`` and
    ``S' = S - Y Y'`` (symmetric by construction, one triangular solve); ``Y`` is kept
    transposed (``yt``), so that the solve and both products run along its rows.
    ``sel`` from :func:`selection`: when ``Fa`` is a scaled selection, the products with
    ``Fa`` only touch its nonzeros (the same numbers as the dense products).
    """
    n = m.shape[0]
    nz, r = Fa.shape
    yt = matrix(work, 0, r, n)
    b = matrix(work, 1, r, r)
    low = matrix(work, 2, r, r)
    y = matrix(work, 3, n, r)
    acc = matrix(work, 4, n, n)
    v = work[5, r:2 * r]
    w = work[5, :r]
    if r > 0 and sel[0] >= 0:
        for c in range(r):
            kc = sel[c]
            fc = Fa[kc, c]
            for i in range(n):
                yt[c, i] = Csz[i, kc] * fc
            for a in range(c + 1):
                ka = sel[a]
                val = (1.0 if a == c else 0.0) + Fa[ka, a] * (Sz[ka, kc] * fc)
                b[a, c] = val
                b[c, a] = val
            v[c] = fc * (zstar[kc] - mz[kc])
    else:
        szf = matrix(work, 3, nz, r)
        for i in range(n):
            for c in range(r):
                s = 0.0
                for k in range(nz):
                    s += Csz[i, k] * Fa[k, c]
                yt[c, i] = s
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
    lower_solve_rows(low, yt)
    whitened_norm2(low, v, w)
    for i in range(n):
        m_out[i] = m[i]
        for c in range(r):
            y[i, c] = yt[c, i]
    for c in range(r):
        wc = w[c]
        for i in range(n):
            m_out[i] += yt[c, i] * wc
    mul_abt(y, y, acc, True)
    for i in range(n):
        for j in range(i, n):
            val = 0.5 * (S[i, j] + S[j, i]) - acc[i, j]
            S_out[i, j] = val
            S_out[j, i] = val
    return True


@leaf
def predict(my: np.ndarray, Syy: np.ndarray, Csy: np.ndarray, Seta: np.ndarray,
            m_p: np.ndarray, S_p: np.ndarray, gain: np.ndarray, work: np.ndarray) -> bool:
    """``S_+ = P + Sigma_eta`` (symmetrised) and ``J = C_sx S_+^-1`` (method section 2, step 3).

    Without process noise (CE) ``S_+ = A S' A'`` is singular, or nearly, where the model
    makes a direction deterministic (a velocity at its bound; a closed-loop prior whose
    gains contract the state from cell to cell): when a variance falls below
    ``PREDICTION_CONDITION`` (``1e-13``) times the mean variance, or the estimated
    condition number of its correlation matrix exceeds ``1 / PREDICTION_CONDITION`` (where
    the filter and the smoother would subtract numbers equal in all but their last
    digits), ``S_+`` gets the smallest diagonal floor that brings it back
    (:func:`~i2c_ros.numerics.linalg.floored_cholesky`): a tiny process noise in the
    directions it lacks. ``J`` stays bounded, as ``C_sx`` vanishes along such a
    direction. False if no floor helps.
    """
    nx = my.shape[0]
    n = Csy.shape[0]
    for i in range(nx):
        m_p[i] = my[i]
    for i in range(nx):
        for j in range(i, nx):
            v = 0.5 * ((Syy[i, j] + Seta[i, j]) + (Syy[j, i] + Seta[j, i]))
            S_p[i, j] = v
            S_p[j, i] = v
    low = matrix(work, 0, nx, nx)
    if not floored_cholesky(S_p, low, PREDICTION_CONDITION, work[2, :2 * nx]):
        return False
    gt = matrix(work, 1, nx, n)
    for i in range(nx):
        for j in range(n):
            gt[i, j] = Csy[j, i]
    lower_solve_rows(low, gt)
    upper_solve_rows(low, gt)
    for i in range(n):
        for j in range(nx):
            gain[i, j] = gt[j, i]
    return True


@leaf
def rts_step(mf: np.ndarray, Sf: np.ndarray, gain: np.ndarray, mpred: np.ndarray,
             Spred: np.ndarray, mnext: np.ndarray, Snext: np.ndarray, ms: np.ndarray,
             Ss: np.ndarray, work: np.ndarray) -> None:
    """RTS smoother step: ``mp_s = m_s' + J (mp_x - m_+)``, ``Sp_s = S_s' + J (Sp_x - S_+) J'``."""
    n, nx = gain.shape
    dm = work[0, :nx]
    Dt = matrix(work, 1, nx, nx)
    T = matrix(work, 2, n, nx)
    acc = matrix(work, 3, n, n)
    for i in range(nx):
        dm[i] = mnext[i] - mpred[i]
        for j in range(nx):
            Dt[j, i] = Snext[i, j] - Spred[i, j]
    for i in range(n):
        s = 0.0
        for k in range(nx):
            s += gain[i, k] * dm[k]
        ms[i] = mf[i] + s
    mul_abt(gain, Dt, T, False)
    mul_abt(T, gain, acc, True)
    for i in range(n):
        for j in range(i, n):
            val = 0.5 * (Sf[i, j] + Sf[j, i]) + acc[i, j]
            Ss[i, j] = val
            Ss[j, i] = val


@leaf
def expected_quadratic_of(mz: np.ndarray, Sz: np.ndarray, W: np.ndarray,
                          zstar: np.ndarray) -> float:
    """``tr(W E[(z - z*)(z - z*)'])`` from the moments ``(mz, Sz)`` of ``z`` (section 5).

    The exact zeros of ``W`` (all but the diagonal for the built-in tasks) add nothing and
    are skipped.
    """
    nz = mz.shape[0]
    total = 0.0
    for i in range(nz):
        ei = mz[i] - zstar[i]
        for j in range(nz):
            w = W[i, j]
            if w != 0.0:
                total += w * (ei * (mz[j] - zstar[j]) + Sz[j, i])
    return total
