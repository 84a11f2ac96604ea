"""Unscented transform points (method section 3).

``2n + 1`` points: ``m +- sqrt(n + lambda) L e_i`` and ``m`` (stored last), with
``lambda = a^2 (n + kappa) - n``, mean weights ``lambda / (n + lambda)`` for the centre and
``1 / (2 (n + lambda))`` otherwise, and covariance weight ``lambda / (n + lambda) + 1 - a^2 +
beta`` for the centre. The mean uses the mean weights (the research code uses covariance
weights for the mean too, which is right only in the cubature special case; we don't).
"""
from __future__ import annotations

import math

import numpy as np

from i2c_ros.numerics.jit import leaf
from i2c_ros.numerics.linalg import cholesky


@leaf
def unscented_points(m: np.ndarray, S: np.ndarray, a: float, beta: float, kappa: float,
                     pts: np.ndarray, wm: np.ndarray, wc: np.ndarray, low: np.ndarray) -> bool:
    """Fill ``pts (2n+1, n)`` and weights (``low``: ``(n, n)`` scratch); False if not PD."""
    n = m.shape[0]
    if not cholesky(S, low):
        return False
    lam = a * a * (n + kappa) - n
    c = math.sqrt(n + lam)
    for i in range(n):
        for j in range(n):
            pts[i, j] = m[j] + c * low[j, i]
            pts[n + i, j] = m[j] - c * low[j, i]
    for j in range(n):
        pts[2 * n, j] = m[j]
    w = 1.0 / (2.0 * (n + lam))
    for i in range(2 * n):
        wm[i] = w
        wc[i] = w
    wm[2 * n] = lam / (n + lam)
    wc[2 * n] = lam / (n + lam) + 1.0 - a * a + beta
    return True
