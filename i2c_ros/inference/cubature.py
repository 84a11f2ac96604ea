"""Spherical cubature points (method section 3; the paper's choice).

``2n`` points ``m +- sqrt(n) L e_i`` with ``L = chol(S)`` and equal weights ``1/(2n)``.
"""
from __future__ import annotations

import math

import numpy as np

from i2c_ros.numerics.jit import leaf
from i2c_ros.numerics.linalg import cholesky


@leaf
def cubature_points(m: np.ndarray, S: np.ndarray, pts: np.ndarray, wm: np.ndarray,
                    wc: np.ndarray, low: np.ndarray) -> bool:
    """Fill ``pts (2n, n)`` and weights (``low``: ``(n, n)`` scratch); False if ``S`` is not PD."""
    n = m.shape[0]
    if not cholesky(S, low):
        return False
    c = math.sqrt(n)
    for i in range(n):
        for j in range(n):
            pts[i, j] = m[j] + c * low[j, i]
            pts[n + i, j] = m[j] - c * low[j, i]
    w = 1.0 / (2 * n)
    for i in range(2 * n):
        wm[i] = w
        wc[i] = w
    return True
