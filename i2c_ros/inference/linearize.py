"""First-order Taylor linearisation (method section 3).

The Jacobian at the mean comes from central differences over ``2n + 1`` points
(``m + eps_i e_i``, ``m - eps_i e_i``, then ``m``): exact up to rounding for linear
functions, so all rules agree on linear dynamics. Moments: ``y(m)``, ``J S J'``, ``S J'``
(:func:`linearized_moments`; :func:`jacobian_moments` from a model's exact Jacobian).
"""
from __future__ import annotations

import numpy as np

from i2c_ros.numerics.jit import inline, leaf


@leaf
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


@leaf
def linearized_moments(S: np.ndarray, pts: np.ndarray, Y: np.ndarray, my: np.ndarray,
                       Syy: np.ndarray, Csy: np.ndarray) -> None:
    """Moments ``(y(m), J S J', S J')`` from the stencil's outputs ``Y (2n+1, ny)``.

    The Jacobian ``J[k, i] = (Y[i, k] - Y[n+i, k]) / (2 h_i)`` is formed on the fly (no
    temporary); ``J S J'`` is computed as ``J (S J')`` and mirrored. Entries of ``J`` that are
    exactly zero (an output that does not depend on a coordinate, as the features do not
    on the inputs) are skipped: the sparsity of the model's Jacobian is used for free.
    """
    n = S.shape[0]
    ny = Y.shape[1]
    for k in range(ny):
        my[k] = Y[2 * n, k]
    for i in range(n):
        for k in range(ny):
            Csy[i, k] = 0.0
    for j in range(n):
        h2 = pts[j, j] - pts[n + j, j]
        for k in range(ny):
            jkj = (Y[j, k] - Y[n + j, k]) / h2
            if jkj != 0.0:
                for i in range(n):
                    Csy[i, k] += S[i, j] * jkj
    for a in range(ny):
        for b in range(ny):
            Syy[a, b] = 0.0
    for j in range(n):
        h2 = pts[j, j] - pts[n + j, j]
        for a in range(ny):
            jaj = (Y[j, a] - Y[n + j, a]) / h2
            if jaj != 0.0:
                for b in range(a, ny):
                    Syy[a, b] += jaj * Csy[j, b]
    for a in range(ny):
        for b in range(a + 1, ny):
            Syy[b, a] = Syy[a, b]


@inline
def sparse_row_times(J: np.ndarray, k: int, cols: np.ndarray, M: np.ndarray, start: int,
                     dst: np.ndarray) -> None:
    """``dst[c] = sum_j J[k, j] M[j, c]`` for ``c >= start`` over the nonzeros of row ``k``.

    Their columns go to the integer scratch ``cols``; the sums run in the order of ``j``,
    four of them side by side.
    """
    count = 0
    for j in range(J.shape[1]):
        if J[k, j] != 0.0:
            cols[count] = j
            count += 1
    c = start
    end = dst.shape[0]
    while c + 3 < end:
        s0 = 0.0
        s1 = 0.0
        s2 = 0.0
        s3 = 0.0
        for q in range(count):
            j = cols[q]
            f = J[k, j]
            s0 += f * M[j, c]
            s1 += f * M[j, c + 1]
            s2 += f * M[j, c + 2]
            s3 += f * M[j, c + 3]
        dst[c] = s0
        dst[c + 1] = s1
        dst[c + 2] = s2
        dst[c + 3] = s3
        c += 4
    while c < end:
        s = 0.0
        for q in range(count):
            j = cols[q]
            s += J[k, j] * M[j, c]
        dst[c] = s
        c += 1


@leaf
def jacobian_moments(S: np.ndarray, J: np.ndarray, Syy: np.ndarray, Csy: np.ndarray,
                     cols: np.ndarray) -> None:
    """``Csy = S J'`` and ``Syy = J S J'`` (as ``J Csy``, mirrored) for an explicit ``J``.

    Only the nonzeros of each row of ``J`` enter (:func:`sparse_row_times`, ``cols`` an
    integer scratch of ``n``): the features' Jacobian is mostly exact zeros and an
    identity. ``S`` is symmetric, so its rows stand for its columns and the loads are
    contiguous. Each entry is the sum of :func:`linearized_moments`, in its order.
    """
    ny = J.shape[0]
    for k in range(ny):
        sparse_row_times(J, k, cols, S, 0, Csy[:, k])
    for k in range(ny):
        sparse_row_times(J, k, cols, Csy, k, Syy[k])
    for a in range(ny):
        for b in range(a + 1, ny):
            Syy[b, a] = Syy[a, b]
