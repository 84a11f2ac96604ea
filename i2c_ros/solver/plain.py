"""The E-step around a task's numpy functions: the path for tasks without a compiled model.

The same per-cell kernels as the compiled pass (:mod:`i2c_ros.solver.estep`, method
section 2), driven from a Python loop that evaluates the user's batched ``dynamics``,
``phi`` and ``phi_T`` at each point set, with the same floors on a covariance that does
not factor (:func:`~i2c_ros.numerics.linalg.floor_for`); a test checks that both paths agree
to 1e-9.
"""
from __future__ import annotations

from collections.abc import Callable

import numpy as np

from i2c_ros.inference.rules import fill_points, floored_points, moments, n_points
from i2c_ros.numerics.linalg import FLOOR_ATTEMPTS, floor_for
from i2c_ros.solver.box_prior import box_update
from i2c_ros.solver.cells import cost_update, joint_prior, predict, rts_step, selection, workspace
from i2c_ros.solver.constants import (
    BOUNDS_ACTIVE,
    BOUNDS_NUV,
    NOT_FINITE,
    NOT_PD,
    OK,
    TERMINAL_COST_UNSMOOTHED,
    TERMINAL_TARGET,
)
from i2c_ros.solver.passes import Cost, Pass, Settings, Terminal
from i2c_ros.solver.squash import mapped, squash_inputs
from i2c_ros.solver.terminal import fuse_target

Array = np.ndarray
Dynamics = Callable[[Array, Array], Array]
Features = Callable[[Array], Array]


def _terminal_cost(phi_T: Features, s: Settings, mx: Array, Sx: Array, cost: Cost,
                   out: Pass, work: Array) -> bool:
    """Terminal-cost update of the prediction ``N(mx, Sx)`` of ``x_H`` into ``out.mT, ST``."""
    nx = mx.shape[0]
    nzt = cost.FT.shape[0]
    selt = np.empty(cost.FT.shape[1], np.int64)
    selection(cost.FT, selt)
    nptx = n_points(s.rule, nx)
    ptx, wmx, wcx = np.empty((nptx, nx)), np.empty(nptx), np.empty(nptx)
    mzt, szt, czt = np.empty(nzt), np.empty((nzt, nzt)), np.empty((nx, nzt))
    for attempt in range(FLOOR_ATTEMPTS):
        if not floor_for(Sx, attempt):
            return False
        if not fill_points(s.rule, mx, Sx, s.prm, ptx, wmx, wcx,
                           work[0, :nx * nx].reshape(nx, nx)):
            continue
        zt = np.ascontiguousarray(phi_T(ptx), dtype=float)
        moments(s.rule, mx, Sx, ptx, zt, wmx, wcx, mzt, szt, czt)
        if cost_update(mx, Sx, mzt, szt, czt, cost.zTstar, cost.FT, selt, out.mT, out.ST,
                       work):
            return True
    return False


def forward_backward_plain(f: Dynamics, phi: Features, phi_T: Features, s: Settings,
                           x0: Array, S0: Array, prior_m: Array, prior_S: Array, cost: Cost,
                           terminal: Terminal, beta: float, out: Pass) -> int:
    """One E-step around numpy functions; ``cost`` holds factors scaled by ``sqrt(alpha)``.

    The input bounds of ``s`` as in the compiled pass: under ``squash`` and ``smooth`` the
    dynamics and the input features see ``map(v)``, under ``nuv`` and ``active`` each cell's
    cost update is followed by its box factor (:func:`~i2c_ros.solver.box_prior.box_update`).
    """
    H, n = prior_m.shape

    def inputs(v: Array) -> Array:
        return squash_inputs(v, s.lo, s.hi, s.bounds, s.margin) if mapped(s.bounds) else v

    nx = x0.shape[0]
    nz = cost.F.shape[0]
    work = workspace(n, nz, cost.FT.shape[0])
    low = work[0, :n * n].reshape(n, n)
    sel = np.empty(cost.F.shape[1], np.int64)
    selection(cost.F, sel)
    npt = n_points(s.rule, n)
    pts, wm, wc = np.empty((npt, n)), np.empty(npt), np.empty(npt)
    mz, Sz, Csz = np.empty(nz), np.empty((nz, nz)), np.empty((n, nz))
    m_s, S_s = np.empty(n), np.empty((n, n))
    P, Csx = np.empty((nx, nx)), np.empty((n, nx))
    mx, Sx = x0, S0
    for t in range(H):
        w = joint_prior(s.mode, s.gate, s.threshold, mx, Sx, prior_m[t], prior_S[t], m_s, S_s,
                        work)
        if w < 0.0:
            return NOT_PD
        out.weight[t] = w
        updated = False
        for attempt in range(FLOOR_ATTEMPTS):
            if not floor_for(S_s, attempt):
                break
            if not fill_points(s.rule, m_s, S_s, s.prm, pts, wm, wc, low):
                continue
            Z = np.concatenate([phi(pts[:, :nx]), inputs(pts[:, nx:])], axis=1)
            moments(s.rule, m_s, S_s, pts, Z, wm, wc, mz, Sz, Csz)
            if cost_update(m_s, S_s, mz, Sz, Csz, cost.zstar, cost.F, sel, out.mf[t],
                           out.Sf[t], work):
                updated = True
                break
        if not updated:
            return NOT_PD
        if s.bounds == BOUNDS_NUV or s.bounds == BOUNDS_ACTIVE:
            box_update(out.mf[t], out.Sf[t], nx, s.box_mean[t], s.box_var[t], np.empty(n))
        if not floored_points(s.rule, out.mf[t], out.Sf[t], s.prm, pts, wm, wc, low):
            return NOT_PD
        Y = np.ascontiguousarray(f(pts[:, :nx], inputs(pts[:, nx:])), dtype=float)
        moments(s.rule, out.mf[t], out.Sf[t], pts, Y, wm, wc, out.mpred[t], P, Csx)
        if not predict(out.mpred[t], P, Csx, s.noise, out.mpred[t], out.Spred[t], out.gain[t],
                       work):
            return NOT_PD
        mx, Sx = out.mpred[t], out.Spred[t]
    if terminal.kind == TERMINAL_TARGET:
        if not fuse_target(mx, Sx, terminal.mean, terminal.cov, beta, out.mT, out.ST):
            return NOT_PD
    elif not _terminal_cost(phi_T, s, mx, Sx, cost, out, work):
        return NOT_PD
    mnext, Snext = out.mT, out.ST
    if terminal.kind == TERMINAL_COST_UNSMOOTHED:
        mnext, Snext = out.mpred[H - 1], out.Spred[H - 1]
    for t in range(H - 1, -1, -1):
        rts_step(out.mf[t], out.Sf[t], out.gain[t], out.mpred[t], out.Spred[t], mnext,
                 Snext, out.ms[t], out.Ss[t], work)
        mnext, Snext = out.ms[t, :nx], out.Ss[t, :nx, :nx]
    finite = all(np.all(np.isfinite(a)) for a in (out.ms, out.Ss, out.mT, out.ST))
    return OK if finite else NOT_FINITE
