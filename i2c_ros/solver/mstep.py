"""The M-step for alpha and the expected cost under the posterior (method section 5).

``E[e e'] = (m_z - z*)(m_z - z*)' + S_z`` with the moments of ``g`` under each cell's
posterior joint (and of ``phi_T`` under the terminal posterior)::

    alpha_new = (nz H + nzT) / (sum_t tr(W E_t) + tr(Qf E_H))

damped by clipping the ratio of ``1/alpha`` to ``[c, 2 - c]`` (``c = 1`` freezes alpha).

:func:`expected_cost` is the reference computation, used by the plain path; the compiled
path computes the same sums inside its backward sweep
(:func:`i2c_ros.solver.estep.backward_sweep`, tested against this one).
"""
from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from i2c_ros.inference.rules import floored_points, moments, n_points
from i2c_ros.numerics.jit import kernel, leaf


@kernel
def posterior_points(rule: int, prm: np.ndarray, ms: np.ndarray, Ss: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
    """Point sets ``(H, npt, n)`` and weights ``(H, npt)`` of every cell's posterior.

    A covariance that does not factor gets a floor in place, as in the compiled pass
    (:func:`~i2c_ros.numerics.linalg.floor_for`); ``ok`` is False if none helps.
    """
    H, n = ms.shape
    npt = n_points(rule, n)
    pts = np.empty((H, npt, n))
    wm = np.empty((H, npt))
    wc = np.empty((H, npt))
    low = np.empty((n, n))
    ok = True
    for t in range(H):
        ok = floored_points(rule, ms[t], Ss[t], prm, pts[t], wm[t], wc[t], low) and ok
    return pts, wm, wc, ok


@kernel
def expected_quadratic(rule: int, m: np.ndarray, S: np.ndarray, pts: np.ndarray,
                       Z: np.ndarray, wm: np.ndarray, wc: np.ndarray, W: np.ndarray,
                       zstar: np.ndarray) -> float:
    """``tr(W E[(z - z*)(z - z*)'])`` for ``z = h(s)``, ``s ~ N(m, S)``, from point values."""
    nz = Z.shape[1]
    mz = np.empty(nz)
    Sz = np.empty((nz, nz))
    C = np.empty((m.shape[0], nz))
    moments(rule, m, S, pts, Z, wm, wc, mz, Sz, C)
    e = mz - zstar
    total = 0.0
    for i in range(nz):
        for j in range(nz):
            total += W[i, j] * (e[i] * e[j] + Sz[j, i])
    return total


@kernel
def running_expected_cost(rule: int, ms: np.ndarray, Ss: np.ndarray, pts: np.ndarray,
                          Z: np.ndarray, wm: np.ndarray, wc: np.ndarray, W: np.ndarray,
                          zstar: np.ndarray) -> float:
    """Sum over cells of the expected running cost, from features ``Z (H, npt, nz)``."""
    total = 0.0
    for t in range(ms.shape[0]):
        total += expected_quadratic(rule, ms[t], Ss[t], pts[t], Z[t], wm[t], wc[t], W, zstar)
    return total


def expected_cost(rule: int, prm: np.ndarray, ms: np.ndarray, Ss: np.ndarray,
                  mT: np.ndarray, ST: np.ndarray, W: np.ndarray, zstar: np.ndarray,
                  Qf: np.ndarray, zTstar: np.ndarray, nx: int,
                  g: Callable[[np.ndarray], np.ndarray],
                  phi_T: Callable[[np.ndarray], np.ndarray]) -> tuple[float, float]:
    """Expected running and terminal cost under the posterior (method section 5).

    ``g`` maps joint points ``(B, n)`` to features ``(B, nz)``; ``phi_T`` maps states.
    """
    pts, wm, wc, _ = posterior_points(rule, prm, ms, Ss)
    H, npt, n = pts.shape
    Z = np.ascontiguousarray(g(pts), dtype=float).reshape(H, npt, -1)
    running = running_expected_cost(rule, ms, Ss, pts, Z, wm, wc, W, zstar)
    terminal = 0.0
    if Qf.shape[0]:
        tp, twm, twc, _ = posterior_points(rule, prm, mT[None, :], ST[None])
        zt = np.ascontiguousarray(phi_T(tp[0]), dtype=float)
        terminal = expected_quadratic(rule, mT, ST, tp[0], zt, twm[0], twc[0], Qf, zTstar)
    return float(running), float(terminal)


@leaf
def alpha_update(alpha: float, expected: float, n_obs: int, damping: float) -> float:
    """Damped M-step ``alpha_new = n_obs / expected``, ``1/alpha`` ratio clipped to ``[c, 2-c]``.

    ``c = 1`` (or a non-finite expected cost) keeps alpha. Compiled, so that the compiled
    EM loop (:func:`i2c_ros.solver.estep.em_compiled`) and the Python one share it.
    """
    if damping >= 1.0 or not math.isfinite(expected) or expected <= 0.0:
        return alpha
    ratio = (expected / n_obs) * alpha
    ratio = min(max(ratio, damping), 2.0 - damping)
    return alpha / ratio
