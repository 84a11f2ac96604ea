"""The compiled per-step arithmetic of plant-side execution (:mod:`i2c_ros.execution.executor`).

One step of the time-varying linear-Gaussian policy with the expert gate, written out as
a controller in another language would (method section 2, "Controller"; section 4): with
``d = x - gate_mean_t``, inside when ``d' gate_inv_t d <= threshold`` (always without
the gate), then ``u = k_t + K_t x`` inside and ``u = mu_t`` outside, clipped to
``[u_min, u_max]``; a command that is not finite after clipping (a NaN, or an infinity
under an infinite limit) is reported, for the caller to replace. It allocates nothing
(:func:`i2c_ros.numerics.jit.leaf`): the caller owns ``u``.
"""
from __future__ import annotations

import numpy as np

from i2c_ros.numerics.jit import leaf


@leaf
def policy_step(K: np.ndarray, k: np.ndarray, mu: np.ndarray, gate_mean: np.ndarray,
                gate_inv: np.ndarray, threshold: float, expert: bool, t: int, x: np.ndarray,
                u_min: np.ndarray, u_max: np.ndarray, u: np.ndarray) -> int:
    """Write the command of step ``t`` for state ``x`` into ``u``.

    Returns :data:`INSIDE` (1) or :data:`OUTSIDE` (0) of the gate, or :data:`NOT_FINITE`
    (-1) when a component of ``u`` is not finite.

    Method sections 2 and 4. ``K (H, nu, nx)``, ``k``, ``mu (H, nu)``, ``gate_mean (H,
    nx)``, ``gate_inv (H, nx, nx)`` (read only with ``expert``).
    """
    nu, nx = K.shape[1], K.shape[2]
    inside = finite = True
    if expert:
        dist = 0.0
        for i in range(nx):
            acc = 0.0
            for j in range(nx):
                acc += gate_inv[t, i, j] * (x[j] - gate_mean[t, j])
            dist += (x[i] - gate_mean[t, i]) * acc
        inside = dist <= threshold
    for i in range(nu):
        if inside:
            acc = k[t, i]
            for j in range(nx):
                acc += K[t, i, j] * x[j]
        else:
            acc = mu[t, i]
        u[i] = acc if acc != acc else min(max(acc, u_min[i]), u_max[i])  # NaN stays
        if u[i] - u[i] != 0.0:
            finite = False
    if not finite:
        return -1
    return 1 if inside else 0


INSIDE, OUTSIDE, NOT_FINITE = 1, 0, -1
"""The codes :func:`policy_step` returns."""

__all__ = ['INSIDE', 'NOT_FINITE', 'OUTSIDE', 'policy_step']
