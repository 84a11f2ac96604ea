"""The approximate-inference rules behind one interface (method section 3).

Every rule returns the moments ``(mean, cov, cross-cov with the input)`` of ``y = h(s)``
for ``s ~ N(m, S)`` from ``h`` evaluated at a rule-specific point set, so the solver
evaluates the (batched) dynamics and features once per point set. The solver's hot loop
calls :func:`fill_points` with a scratch buffer; :func:`make_points` allocates it.
"""
from __future__ import annotations

import numpy as np

from i2c_ros.inference.cubature import cubature_points
from i2c_ros.inference.linearize import linearize_points, linearized_moments
from i2c_ros.inference.unscented import unscented_points
from i2c_ros.numerics.jit import kernel, leaf
from i2c_ros.numerics.linalg import FLOOR_ATTEMPTS, floor_for

LINEARIZE = 0
CUBATURE = 1
UNSCENTED = 2
RULES = {'linearize': LINEARIZE, 'cubature': CUBATURE, 'unscented': UNSCENTED}


def rule_id(name: str) -> int:
    """The id of an inference rule by name; unknown names raise ``ValueError``."""
    try:
        return RULES[name]
    except KeyError:
        raise ValueError(
            f"unknown inference {name!r}; choose one of {', '.join(RULES)}") from None


@leaf
def n_points(rule: int, n: int) -> int:
    """Number of points of ``rule`` in dimension ``n``."""
    return 2 * n if rule == CUBATURE else 2 * n + 1


@leaf
def fill_points(rule: int, m: np.ndarray, S: np.ndarray, prm: np.ndarray, pts: np.ndarray,
                wm: np.ndarray, wc: np.ndarray, low: np.ndarray) -> bool:
    """Points (and weights) of ``rule`` for ``N(m, S)``, ``low`` an ``(n, n)`` scratch.

    ``prm = [ut_alpha, ut_beta, ut_kappa, lin_eps]``. False if ``S`` is not positive
    definite (linearisation does not factor ``S`` and always succeeds).
    """
    if rule == CUBATURE:
        return cubature_points(m, S, pts, wm, wc, low)
    if rule == UNSCENTED:
        return unscented_points(m, S, prm[0], prm[1], prm[2], pts, wm, wc, low)
    linearize_points(m, prm[3], pts)
    return True


@leaf
def floored_points(rule: int, m: np.ndarray, S: np.ndarray, prm: np.ndarray,
                   pts: np.ndarray, wm: np.ndarray, wc: np.ndarray, low: np.ndarray) -> bool:
    """:func:`fill_points`, with ``S`` given a diagonal floor in place while it does not factor.

    The smallest of :data:`~i2c_ros.numerics.linalg.FLOOR_LEVELS` that lets the rule
    factor ``S`` (:func:`~i2c_ros.numerics.linalg.floor_for`); an ``S`` that factors is
    not touched. False if none helps.
    """
    if fill_points(rule, m, S, prm, pts, wm, wc, low):
        return True
    for attempt in range(1, FLOOR_ATTEMPTS):
        if not floor_for(S, attempt):
            return False
        if fill_points(rule, m, S, prm, pts, wm, wc, low):
            return True
    return False


@kernel
def make_points(rule: int, m: np.ndarray, S: np.ndarray, prm: np.ndarray, pts: np.ndarray,
                wm: np.ndarray, wc: np.ndarray) -> bool:
    """:func:`fill_points` with its own scratch."""
    n = m.shape[0]
    return fill_points(rule, m, S, prm, pts, wm, wc, np.empty((n, n)))


@leaf
def moments(rule: int, m: np.ndarray, S: np.ndarray, pts: np.ndarray, Y: np.ndarray,
            wm: np.ndarray, wc: np.ndarray, my: np.ndarray, Syy: np.ndarray,
            Csy: np.ndarray) -> None:
    """Mean ``my``, covariance ``Syy`` and cross-covariance ``Csy (n, ny)`` of ``y``.

    ``pts`` from :func:`fill_points`: the sigma points come in pairs ``m +- d_p``
    (``p < n``) with equal weights, plus the centre (``d = 0``) for unscented, so
    ``Csy = sum_p wc_p d_p (y(m + d_p) - y(m - d_p))'`` over the first ``n`` points.
    """
    if rule == LINEARIZE:
        linearized_moments(S, pts, Y, my, Syy, Csy)
        return
    npts, ny = Y.shape
    n = m.shape[0]
    for k in range(ny):
        s = 0.0
        for p in range(npts):
            s += wm[p] * Y[p, k]
        my[k] = s
    for a in range(ny):
        for b in range(a, ny):
            s = 0.0
            for p in range(npts):
                s += wc[p] * (Y[p, a] - my[a]) * (Y[p, b] - my[b])
            Syy[a, b] = s
            Syy[b, a] = s
    for i in range(n):
        for k in range(ny):
            s = 0.0
            for p in range(n):
                s += wc[p] * (pts[p, i] - m[i]) * (Y[p, k] - Y[n + p, k])
            Csy[i, k] = s
