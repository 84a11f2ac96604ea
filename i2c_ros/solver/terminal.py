"""The covariance-control terminal posterior inside the compiled E-step (method section 6).

The paper's fusion of the target with the tempered forward prediction,
``p(x_H) ∝ N(x; mu*, Sigma*) N(x; m_+, S_+)^beta``; :mod:`.covariance_control` explains
how the iteration uses it (and the closed-loop reference it fuses with instead).
"""
from __future__ import annotations

import numpy as np

from i2c_ros.numerics.jit import kernel
from i2c_ros.numerics.linalg import spd_inverse, symmetrize


@kernel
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
