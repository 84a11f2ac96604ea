"""First-order Taylor linearisation (method page section 3).

The Jacobian at the mean comes from central differences over ``2n + 1`` points
(``m + eps_i e_i``, ``m - eps_i e_i``, then ``m``): exact up to rounding for linear
functions, so all rules agree on linear dynamics. Moments: ``y(m)``, ``J S J'``, ``S J'``.
"""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def linearize_points(m: np.ndarray, eps: float, pts: np.ndarray) -> None:
    """Fill ``pts (2n+1, n)`` with the central-difference stencil around ``m``."""
    n = m.shape[0]
    for i in range(n):
        h = eps * max(1.0, abs(m[i]))
        for j in range(n):
            pts[i, j] = m[j]
            pts[n + i, j] = m[j]
        pts[i, i] += h
        pts[n + i, i] -= h
    for j in range(n):
        pts[2 * n, j] = m[j]


@njit(cache=True, nogil=True)
def linearized_moments(S: np.ndarray, pts: np.ndarray, Y: np.ndarray, my: np.ndarray,
                       Syy: np.ndarray, Csy: np.ndarray) -> None:
    """Moments ``(y(m), J S J', S J')`` from the stencil's outputs ``Y (2n+1, ny)``."""
    n = S.shape[0]
    ny = Y.shape[1]
    jac = np.empty((ny, n))
    for i in range(n):
        h2 = pts[i, i] - pts[n + i, i]
        for k in range(ny):
            jac[k, i] = (Y[i, k] - Y[n + i, k]) / h2
    for k in range(ny):
        my[k] = Y[2 * n, k]
    for i in range(n):
        for k in range(ny):
            s = 0.0
            for j in range(n):
                s += S[i, j] * jac[k, j]
            Csy[i, k] = s
    for a in range(ny):
        for b in range(ny):
            s = 0.0
            for j in range(n):
                s += jac[a, j] * Csy[j, b]
            Syy[a, b] = s
