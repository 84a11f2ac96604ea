"""The policy read out of the posterior: ``p(u | x)`` of every cell (method section 2).

"Controller" of docs/method.md: ``K_t = Sp_ux Sp_x^-1``, ``k_t = mp_u - K_t mp_x``,
``Sigma_t = Sp_u - K_t Sp_ux'``, and ``Sp_x^-1`` for the expert gate (section 4).
"""
from __future__ import annotations

import numpy as np

from i2c_ros.numerics.jit import kernel
from i2c_ros.numerics.linalg import cho_solve_right, cholesky


@kernel
def controller(ms: np.ndarray, Ss: np.ndarray, nx: int, K: np.ndarray, k: np.ndarray,
               Sigma: np.ndarray, Sx_inv: np.ndarray) -> bool:
    """The conditional ``p(u | x)`` of every posterior cell (method section 2, "Controller").

    ``K_t = Sp_ux Sp_x^-1``, ``k_t = mp_u - K_t mp_x``, ``Sigma_t = Sp_u - K_t Sp_ux'``
    (symmetrised) and ``Sp_x^-1`` for the expert gate; False if an ``Sp_x`` is not PD.
    """
    H, n = ms.shape
    nu = n - nx
    low = np.empty((nx, nx))
    eye = np.zeros((nx, nx))
    for i in range(nx):
        eye[i, i] = 1.0
    for t in range(H):
        if not cholesky(Ss[t, :nx, :nx], low):
            return False
        cho_solve_right(low, Ss[t, nx:, :nx], K[t])
        cho_solve_right(low, eye, Sx_inv[t])
        for i in range(nu):
            s = 0.0
            for j in range(nx):
                s += K[t, i, j] * ms[t, j]
            k[t, i] = ms[t, nx + i] - s
        for i in range(nu):
            for j in range(i, nu):
                a = 0.0
                b = 0.0
                for c in range(nx):
                    a += K[t, i, c] * Ss[t, nx + j, c]
                    b += K[t, j, c] * Ss[t, nx + i, c]
                v = 0.5 * ((Ss[t, nx + i, nx + j] - a) + (Ss[t, nx + j, nx + i] - b))
                Sigma[t, i, j] = v
                Sigma[t, j, i] = v
    return True

def conditionals(ms: np.ndarray, Ss: np.ndarray, nx: int
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``K, k, Sigma_{u|x}, Sp_x^-1`` of every cell; numpy's solver if a kernel factor fails."""
    H, n = ms.shape
    nu = n - nx
    K, k = np.empty((H, nu, nx)), np.empty((H, nu))
    Sigma, Sx_inv = np.empty((H, nu, nu)), np.empty((H, nx, nx))
    if controller(ms, Ss, nx, K, k, Sigma, Sx_inv):
        return K, k, Sigma, Sx_inv
    Sx, Sux, Su = Ss[:, :nx, :nx], Ss[:, nx:, :nx], Ss[:, nx:, nx:]
    K = np.swapaxes(np.linalg.solve(Sx, np.swapaxes(Sux, 1, 2)), 1, 2)
    k = ms[:, nx:] - np.einsum('tij,tj->ti', K, ms[:, :nx])
    Sigma = Su - np.einsum('tij,tkj->tik', K, Sux)
    Sigma = 0.5 * (Sigma + np.swapaxes(Sigma, 1, 2))
    return K, k, Sigma, np.linalg.inv(Sx)
