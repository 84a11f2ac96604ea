"""The compiled E-step: Gaussian message passing over the joint state-action (method section 2).

Forward filter, for ``t = 0..H-1`` with incoming state message ``N(m_x, S_x)``: the joint
prior of the mode, the cost update and the dynamics prediction (the per-cell kernels of
:mod:`i2c_ros.solver.cells`; for a model linearised with its own Jacobians, the cost update
and expected cost of :mod:`i2c_ros.solver.jacobian_cost`). Terminal: the prediction of
``x_H`` is kept apart from its posterior (terminal-cost update, or covariance-control
fusion, :mod:`.terminal`). Backward: Rauch-Tung-Striebel from the terminal posterior, fused
with the M-step's expected cost (section 5); ``TERMINAL_COST_UNSMOOTHED`` starts it from the
prediction instead, as the research code's quadrature path does (section 2, step 4), for
ablations.

Stiff robots: a covariance that should be positive semi-definite but that rounding, or a
model that makes a direction deterministic (a velocity at its bound, a state the cost has
pinned, with no process noise under CE), has left singular or slightly indefinite is
repaired where it is factored: it gets the smallest diagonal floor of
:data:`~i2c_ros.numerics.linalg.FLOOR_LEVELS` with which the step succeeds
(:func:`~i2c_ros.numerics.linalg.floor_for`), in place, so that the smoother sees the
matrix the filter used. A covariance that factors is not touched: the same numbers as
without the repair.

The model enters as first-class functions (:mod:`i2c_ros.tasks.model`), so this code is
compiled and cached once for every model; :func:`forward_backward_compiled` is the
entry point of one pass (:func:`i2c_ros.numerics.jit.entry`), :func:`e_step` the pass that the
compiled EM loop (:mod:`i2c_ros.solver.em`) repeats with its temporaries allocated once.
"""
from __future__ import annotations

import math

import numpy as np

from i2c_ros.inference.linearize import jacobian_moments
from i2c_ros.inference.rules import LINEARIZE, fill_points, floored_points, moments
from i2c_ros.numerics.jit import entry, inline, kernel, leaf
from i2c_ros.numerics.linalg import FLOOR_ATTEMPTS, all_finite, floor_for, matrix
from i2c_ros.solver.box_prior import box_update
from i2c_ros.solver.cells import (
    cost_update,
    expected_quadratic_of,
    joint_prior,
    predict,
    rts_step,
    selection,
)
from i2c_ros.solver.constants import (
    BOUNDS_ACTIVE,
    BOUNDS_NUV,
    NOT_FINITE,
    NOT_PD,
    OK,
    TERMINAL_COST_UNSMOOTHED,
    TERMINAL_TARGET,
)
from i2c_ros.solver.jacobian_cost import (
    expected_cost_rows,
    row_pattern,
    sequential_cost_update,
)
from i2c_ros.solver.passes import Cost, Model, Pass, Scratch, Settings, Terminal, scratch
from i2c_ros.solver.squash import input_map, input_map_slope, mapped, squash_rows
from i2c_ros.solver.terminal import fuse_target
from i2c_ros.tasks.model import FUNCTION_TYPES


@leaf
def running_features(model: Model, s: Settings, nx: int, pts: np.ndarray,
                     Z: np.ndarray) -> None:
    """``Z = [phi(x); u]`` at joint points ``pts`` (``u = map(v)`` under ``squash``, ``smooth``)."""
    nphi = Z.shape[1] - (pts.shape[1] - nx)
    model.features(model.params, pts[:, :nx], Z[:, :nphi])
    squashed = mapped(s.bounds)
    for b in range(pts.shape[0]):
        for i in range(pts.shape[1] - nx):
            v = pts[b, nx + i]
            Z[b, nphi + i] = input_map(s.bounds, v, s.lo[i], s.hi[i], s.margin) if squashed \
                else v


@inline
def exact_linearization(model: Model, s: Settings) -> bool:
    """Whether the cells linearise with the model's own Jacobians (method section 3)."""
    return s.rule == LINEARIZE and model.jacobians


@inline
def features_at_mean(model: Model, s: Settings, nx: int, m: np.ndarray, scr: Scratch) -> None:
    """``scr.mz = z(m)`` and ``scr.jz = dz/ds`` at ``m`` from the model, with its pattern.

    Under ``squash`` and ``smooth`` the input rows are ``map(v)`` and its slope.
    """
    nphi = scr.mz.shape[0] - (m.shape[0] - nx)
    model.features_jacobian(model.params, m[:nx], scr.mz[:nphi], scr.jz[:nphi, :nx])
    if mapped(s.bounds):
        for i in range(nx, m.shape[0]):
            lo, hi = s.lo[i - nx], s.hi[i - nx]
            scr.mz[nphi + i - nx] = input_map(s.bounds, m[i], lo, hi, s.margin)
            scr.jz[nphi + i - nx, i] = input_map_slope(s.bounds, m[i], lo, hi, s.margin)
    else:
        for i in range(nx, m.shape[0]):
            scr.mz[nphi + i - nx] = m[i]
    row_pattern(scr.jz, scr.jcount, scr.jcols)


@inline
def feature_moments(model: Model, s: Settings, nx: int, m: np.ndarray, S: np.ndarray,
                    scr: Scratch) -> bool:
    """Moments ``(scr.mz, scr.Sz, scr.Csz)`` of ``z = [phi(x); u]`` under ``N(m, S)``.

    By the rule's points (method section 3). False if ``S`` is not PD.
    """
    if not fill_points(s.rule, m, S, s.prm, scr.pts, scr.wm, scr.wc,
                       matrix(scr.work, 0, m.shape[0], m.shape[0])):
        return False
    running_features(model, s, nx, scr.pts, scr.Z)
    moments(s.rule, m, S, scr.pts, scr.Z, scr.wm, scr.wc, scr.mz, scr.Sz, scr.Csz)
    return True


@inline
def cost_cell(model: Model, s: Settings, nx: int, cost: Cost, m: np.ndarray, S: np.ndarray,
              m_out: np.ndarray, S_out: np.ndarray, scr: Scratch) -> bool:
    """The cost update of a cell (method section 2, step 2); False on a failed pivot.

    :func:`cost_cell_once`, repeated with a floor on the prior ``S``
    (:func:`~i2c_ros.numerics.linalg.floor_for`) while it fails.
    """
    if cost_cell_once(model, s, nx, cost, m, S, m_out, S_out, scr):
        return True
    return cost_cell_floored(model, s, nx, cost, m, S, m_out, S_out, scr)


@leaf
def cost_cell_floored(model: Model, s: Settings, nx: int, cost: Cost, m: np.ndarray,
                      S: np.ndarray, m_out: np.ndarray, S_out: np.ndarray,
                      scr: Scratch) -> bool:
    """:func:`cost_cell_once` after each floor on ``S`` in turn, until one succeeds."""
    for attempt in range(1, FLOOR_ATTEMPTS):
        if not floor_for(S, attempt):
            return False
        if cost_cell_once(model, s, nx, cost, m, S, m_out, S_out, scr):
            return True
    return False


@inline
def cost_cell_once(model: Model, s: Settings, nx: int, cost: Cost, m: np.ndarray,
                   S: np.ndarray, m_out: np.ndarray, S_out: np.ndarray, scr: Scratch) -> bool:
    """One try of the cost update of a cell; False on a failed pivot.

    With the model's Jacobians, the rows of the linearised observation one at a time
    (:mod:`i2c_ros.solver.jacobian_cost`); else from the features' moments (False also
    when ``S`` is not PD for the rule's points).
    """
    if exact_linearization(model, s):
        features_at_mean(model, s, nx, m, scr)
        return sequential_cost_update(m, S, scr.mz, scr.jz, scr.jcount, scr.jcols,
                                      cost.zstar, cost.F, scr.sel, m_out, S_out, scr.cols,
                                      scr.work)
    if not feature_moments(model, s, nx, m, S, scr):
        return False
    return cost_update(m, S, scr.mz, scr.Sz, scr.Csz, cost.zstar, cost.F, scr.sel, m_out,
                       S_out, scr.work)


@inline
def cell_expected_cost(model: Model, s: Settings, nx: int, cost: Cost, m: np.ndarray,
                       S: np.ndarray, scr: Scratch) -> float:
    """The M-step's expected running cost of a cell under ``N(m, S)`` (section 5).

    The rule's points need a factor of ``S`` (the exact linearisation needs none): an
    ``S`` that does not factor gets a floor in place
    (:func:`~i2c_ros.numerics.linalg.floor_for`); NaN if none helps, or if the features
    are not finite.
    """
    if exact_linearization(model, s):
        features_at_mean(model, s, nx, m, scr)
        return expected_cost_rows(scr.mz, scr.jz, scr.jcount, scr.jcols, S, cost.W,
                                  cost.zstar)
    if not floored_points(s.rule, m, S, s.prm, scr.pts, scr.wm, scr.wc,
                          matrix(scr.work, 0, m.shape[0], m.shape[0])):
        return np.nan
    running_features(model, s, nx, scr.pts, scr.Z)
    moments(s.rule, m, S, scr.pts, scr.Z, scr.wm, scr.wc, scr.mz, scr.Sz, scr.Csz)
    return expected_quadratic_of(scr.mz, scr.Sz, cost.W, cost.zstar)


@inline
def dynamics_moments(model: Model, s: Settings, nx: int, m: np.ndarray, S: np.ndarray,
                     my: np.ndarray, Syy: np.ndarray, Csy: np.ndarray, scr: Scratch) -> bool:
    """Moments of ``x' = f(x, u)`` under ``N(m, S)``.

    From the model's Jacobian (:func:`exact_linearization`) or by the rule's points, as
    :func:`feature_moments` (an ``S`` that does not factor gets a floor in place,
    :func:`~i2c_ros.numerics.linalg.floor_for`).
    """
    squashed = mapped(s.bounds)
    if exact_linearization(model, s):
        if squashed:
            squashed_jacobian(model, s, nx, m, my, scr)
        else:
            model.dynamics_jacobian(model.params, m, my, scr.jd)
        jacobian_moments(S, scr.jd, Syy, Csy, scr.cols)
        return True
    if not floored_points(s.rule, m, S, s.prm, scr.pts, scr.wm, scr.wc,
                          matrix(scr.work, 0, m.shape[0], m.shape[0])):
        return False
    if squashed:
        squash_rows(scr.pts[:, nx:], s.lo, s.hi, scr.U, s.bounds, s.margin)
        model.dynamics(model.params, scr.pts[:, :nx], scr.U, scr.Y)
    else:
        model.dynamics(model.params, scr.pts[:, :nx], scr.pts[:, nx:], scr.Y)
    moments(s.rule, m, S, scr.pts, scr.Y, scr.wm, scr.wc, my, Syy, Csy)
    return True


@leaf
def squashed_jacobian(model: Model, s: Settings, nx: int, m: np.ndarray, my: np.ndarray,
                      scr: Scratch) -> None:
    """``my = f(x, map(v))`` and ``scr.jd = df/d[x; v]`` at ``m`` (the chain rule)."""
    for i in range(m.shape[0]):
        scr.zs[i] = m[i] if i < nx else input_map(s.bounds, m[i], s.lo[i - nx], s.hi[i - nx],
                                                  s.margin)
    model.dynamics_jacobian(model.params, scr.zs, my, scr.jd)
    for i in range(nx, m.shape[0]):
        slope = input_map_slope(s.bounds, m[i], s.lo[i - nx], s.hi[i - nx], s.margin)
        for r in range(nx):
            scr.jd[r, i] *= slope


@leaf
def forward_sweep(model: Model, s: Settings, x0: np.ndarray, S0: np.ndarray,
                  prior_m: np.ndarray, prior_S: np.ndarray, cost: Cost, out: Pass,
                  scr: Scratch) -> int:
    """Forward filter over the cells (method section 2, steps 1-3)."""
    H, n = prior_m.shape
    nx = x0.shape[0]
    work = scr.work
    mx = x0
    Sx = S0
    for t in range(H):
        w = joint_prior(s.mode, s.gate, s.threshold, mx, Sx, prior_m[t], prior_S[t], scr.m_s,
                        scr.S_s, work)
        if w < 0.0:
            return NOT_PD
        out.weight[t] = w
        if not cost_cell(model, s, nx, cost, scr.m_s, scr.S_s, out.mf[t], out.Sf[t], scr):
            return NOT_PD
        if s.bounds == BOUNDS_NUV or s.bounds == BOUNDS_ACTIVE:
            box_update(out.mf[t], out.Sf[t], nx, s.box_mean[t], s.box_var[t], scr.zs)
        if not dynamics_moments(model, s, nx, out.mf[t], out.Sf[t], out.mpred[t], scr.P,
                                scr.Csx, scr):
            return NOT_PD
        if not predict(out.mpred[t], scr.P, scr.Csx, s.noise, out.mpred[t], out.Spred[t],
                       out.gain[t], work):
            return NOT_PD
        mx = out.mpred[t]
        Sx = out.Spred[t]
    return OK


@leaf
def terminal_update(model: Model, s: Settings, mx: np.ndarray, Sx: np.ndarray, cost: Cost,
                    mT: np.ndarray, ST: np.ndarray, scr: Scratch) -> bool:
    """Terminal-cost update of the prediction of ``x_H`` (method section 2, step 4).

    Repeated with a floor on the prediction's covariance
    (:func:`~i2c_ros.numerics.linalg.floor_for`) while it fails.
    """
    nx = mx.shape[0]
    low = matrix(scr.work, 0, nx, nx)
    for attempt in range(FLOOR_ATTEMPTS):
        if not floor_for(Sx, attempt):
            return False
        if not floored_points(s.rule, mx, Sx, s.prm, scr.ptx, scr.wm, scr.wc, low):
            return False
        model.terminal_features(model.params, scr.ptx, scr.zt)
        moments(s.rule, mx, Sx, scr.ptx, scr.zt, scr.wm, scr.wc, scr.mzt, scr.szt, scr.czt)
        if cost_update(mx, Sx, scr.mzt, scr.szt, scr.czt, cost.zTstar, cost.FT, scr.selt, mT,
                       ST, scr.work):
            return True
    return False


@leaf
def backward_sweep(model: Model, s: Settings, cost: Cost, out: Pass, m0: np.ndarray,
                   S0: np.ndarray, expected: np.ndarray, scr: Scratch) -> None:
    """RTS smoother from ``N(m0, S0)``, fused with the M-step's expected cost.

    ``N(m0, S0)`` is the terminal posterior ``N(mT, ST)`` (or, for the unsmoothed
    ablation, the prediction). ``expected = [running, terminal]`` under the posterior
    (method section 5, the terminal term under ``N(mT, ST)``), NaN when a posterior
    covariance is not positive definite; the terminal term only if ``Qf`` is not empty.
    """
    H, n = out.ms.shape
    nx = out.mT.shape[0]
    ok = True
    for t in range(H - 1, -1, -1):
        if t == H - 1:
            rts_step(out.mf[t], out.Sf[t], out.gain[t], out.mpred[t], out.Spred[t], m0, S0,
                     out.ms[t], out.Ss[t], scr.work)
        else:
            rts_step(out.mf[t], out.Sf[t], out.gain[t], out.mpred[t], out.Spred[t],
                     out.ms[t + 1, :nx], out.Ss[t + 1, :nx, :nx], out.ms[t], out.Ss[t],
                     scr.work)
        scr.cells[t] = cell_expected_cost(model, s, nx, cost, out.ms[t], out.Ss[t], scr)
        if math.isnan(scr.cells[t]):
            ok = False
    running = 0.0
    for t in range(H):
        running += scr.cells[t]
    terminal = 0.0
    if cost.Qf.shape[0] > 0:
        if floored_points(s.rule, out.mT, out.ST, s.prm, scr.ptx, scr.wm, scr.wc,
                          matrix(scr.work, 0, nx, nx)):
            model.terminal_features(model.params, scr.ptx, scr.zt)
            moments(s.rule, out.mT, out.ST, scr.ptx, scr.zt, scr.wm, scr.wc, scr.mzt, scr.szt,
                    scr.czt)
            terminal = expected_quadratic_of(scr.mzt, scr.szt, cost.Qf, cost.zTstar)
        else:
            ok = False
    expected[0] = running if ok else np.nan
    expected[1] = terminal if ok else np.nan


@kernel
def e_step(model: Model, s: Settings, x0: np.ndarray, S0: np.ndarray, prior_m: np.ndarray,
           prior_S: np.ndarray, cost: Cost, terminal: Terminal, beta: float, out: Pass,
           expected: np.ndarray, scr: Scratch) -> int:
    """One compiled E-step with the fused expected cost, temporaries from :func:`scratch`.

    The prior may be the posterior buffers themselves (``prior_m is out.ms``): the forward
    sweep has read it before the backward sweep overwrites it.
    """
    selection(cost.F, scr.sel)
    selection(cost.FT, scr.selt)
    status = forward_sweep(model, s, x0, S0, prior_m, prior_S, cost, out, scr)
    if status != OK:
        return status
    last = prior_m.shape[0] - 1
    if terminal.kind == TERMINAL_TARGET:
        if not fuse_target(out.mpred[last], out.Spred[last], terminal.mean, terminal.cov, beta,
                           out.mT, out.ST):
            return NOT_PD
    elif not terminal_update(model, s, out.mpred[last], out.Spred[last], cost, out.mT, out.ST,
                             scr):
        return NOT_PD
    m_start, S_start = out.mT, out.ST
    if terminal.kind == TERMINAL_COST_UNSMOOTHED:
        m_start, S_start = out.mpred[last], out.Spred[last]
    backward_sweep(model, s, cost, out, m_start, S_start, expected, scr)
    if not (all_finite(out.ms) and all_finite(out.Ss) and all_finite(out.mT)
            and all_finite(out.ST)):
        return NOT_FINITE
    return OK


@entry(*FUNCTION_TYPES)
def forward_backward_compiled(dynamics: object, features: object, terminal_features: object,
                              dynamics_jacobian: object, features_jacobian: object,
                              params: np.ndarray, jacobians: bool, s: Settings,
                              x0: np.ndarray, S0: np.ndarray,
                              prior_m: np.ndarray, prior_S: np.ndarray, cost: Cost,
                              terminal: Terminal, beta: float, out: Pass,
                              expected: np.ndarray) -> int:
    """One E-step, fully compiled; returns a status code (``constants.OK`` on success).

    ``cost`` holds the factors already scaled by ``sqrt(alpha)``. Fused into the backward
    sweep: the expected running and terminal cost under the posterior (method section 5),
    into ``expected = [running, terminal]`` (NaN when a posterior covariance is not
    positive definite).
    """
    model = Model(dynamics, features, terminal_features, dynamics_jacobian, features_jacobian,
                  params, jacobians)
    H, n = prior_m.shape
    scr = scratch(s.rule, H, x0.shape[0], n, cost.F.shape[0], cost.FT.shape[0],
                  cost.F.shape[1], cost.FT.shape[1])
    return e_step(model, s, x0, S0, prior_m, prior_S, cost, terminal, beta, out, expected, scr)
