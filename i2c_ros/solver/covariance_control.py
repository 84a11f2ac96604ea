"""Covariance control: the terminal posterior set by the target (method page section 6).

``p(x_H) ∝ N(x; mu*, Sigma*) N(x; m_+, S_+)^beta`` with ``0 <= beta <= 1``: the
tempered forward prediction fused with the target. ``beta = 0`` is the exact hard
constraint for a linear-Gaussian system; ``beta`` is annealed towards 0 over iterations.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from i2c_ros.linalg import spd_inverse, symmetrize


@njit(cache=True, nogil=True)
def fuse_target(m_pred: np.ndarray, S_pred: np.ndarray, target_mean: np.ndarray,
                target_cov: np.ndarray, beta: float, m_out: np.ndarray,
                S_out: np.ndarray) -> bool:
    """Terminal posterior of covariance control; False if a covariance is not PD."""
    n = m_pred.shape[0]
    lam_t = np.empty((n, n))
    if not spd_inverse(target_cov, lam_t):
        return False
    info = lam_t.copy()
    vec = lam_t @ target_mean
    if beta > 0.0:
        lam_p = np.empty((n, n))
        if not spd_inverse(S_pred, lam_p):
            return False
        info += beta * lam_p
        vec += beta * (lam_p @ m_pred)
    if not spd_inverse(info, S_out):
        return False
    symmetrize(S_out)
    m_out[:] = S_out @ vec
    return True


def beta_schedule(iteration: int) -> float:
    """Annealing temperature of iteration ``iteration >= 1``: ``1 / iteration`` (section 6)."""
    return 1.0 / max(int(iteration), 1)
