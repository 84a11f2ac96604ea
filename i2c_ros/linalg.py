"""Small dense linear algebra for the compiled per-step kernels.

The matrices of one i2c cell are tiny (``n = nx + nu`` of 3 to 50), where hand-written
loops beat a LAPACK or BLAS call's overhead and its temporaries; every kernel here is
numba-compiled (``nogil``, cached, :mod:`i2c_ros.jit`), writes into buffers given by the
caller instead of allocating, and reports a non-positive-definite matrix through its
return value instead of raising (method section 2 asks for symmetrised,
positive-definite covariances). Arguments may be views (``a[:k, :k]`` of a larger
work buffer): only their shapes count.
"""
from __future__ import annotations

import math

import numpy as np

from i2c_ros.jit import kernel, leaf


@leaf
def symmetrize(a: np.ndarray) -> None:
    """In place ``a <- (a + a') / 2``."""
    n = a.shape[0]
    for i in range(n):
        for j in range(i + 1, n):
            v = 0.5 * (a[i, j] + a[j, i])
            a[i, j] = v
            a[j, i] = v


@leaf
def cholesky(a: np.ndarray, out: np.ndarray) -> bool:
    """Lower Cholesky factor of symmetric ``a`` into ``out``; False if not positive definite."""
    n = a.shape[0]
    for j in range(n):
        s = a[j, j]
        for k in range(j):
            s -= out[j, k] * out[j, k]
        if not s > 0.0:
            return False
        d = math.sqrt(s)
        out[j, j] = d
        for i in range(j + 1, n):
            s = a[i, j]
            for k in range(j):
                s -= out[i, k] * out[j, k]
            out[i, j] = s / d
        for i in range(j):
            out[i, j] = 0.0
    return True


@leaf
def cho_solve(low: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """Solve ``(L L') X = B`` for ``X`` (``B`` of shape ``(n, m)``) into ``out``."""
    n, m = b.shape
    for c in range(m):
        for i in range(n):
            s = b[i, c]
            for k in range(i):
                s -= low[i, k] * out[k, c]
            out[i, c] = s / low[i, i]
        for i in range(n - 1, -1, -1):
            s = out[i, c]
            for k in range(i + 1, n):
                s -= low[k, i] * out[k, c]
            out[i, c] = s / low[i, i]


@leaf
def cho_solve_right(low: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """``X = B (L L')^-1`` for ``B`` of shape ``(m, n)`` into ``out`` (``out`` may be ``b``).

    Row ``r`` of ``X`` solves ``(L L') x = b_r'``: the transpose of :func:`cho_solve` on
    ``B'`` without forming either transpose. The rows advance together, one unknown at a
    time, so that their independent substitution chains overlap in the CPU.
    """
    m, n = b.shape
    lower_solve_right(low, b, out)
    for i in range(n - 1, -1, -1):
        d = low[i, i]
        for r in range(m):
            s = out[r, i]
            for k in range(i + 1, n):
                s -= low[k, i] * out[r, k]
            out[r, i] = s / d


@leaf
def lower_solve_right(low: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """``X = B L^-T`` for ``B`` of shape ``(m, n)`` into ``out`` (``out`` may be ``b``).

    The forward half of :func:`cho_solve_right`: ``X X' = B (L L')^-1 B'``, so a
    symmetric product with ``(L L')^-1`` costs one substitution and one product.
    """
    m, n = b.shape
    for i in range(n):
        d = low[i, i]
        for r in range(m):
            s = b[r, i]
            for k in range(i):
                s -= low[i, k] * out[r, k]
            out[r, i] = s / d


@leaf
def whitened_norm2(low: np.ndarray, d: np.ndarray, y: np.ndarray) -> float:
    """``d' (L L')^-1 d = |L^-1 d|^2`` by forward substitution (``y``: scratch of ``d``'s size)."""
    n = d.shape[0]
    q = 0.0
    for i in range(n):
        s = d[i]
        for k in range(i):
            s -= low[i, k] * y[k]
        v = s / low[i, i]
        y[i] = v
        q += v * v
    return q


@kernel
def spd_solve(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> bool:
    """Solve ``A X = B`` for symmetric positive-definite ``A``; False if ``A`` is not."""
    n = a.shape[0]
    low = np.empty((n, n))
    if not cholesky(a, low):
        return False
    cho_solve(low, b, out)
    return True


@kernel
def spd_inverse(a: np.ndarray, out: np.ndarray) -> bool:
    """Inverse of a symmetric positive-definite matrix; False if it is not."""
    return spd_solve(a, np.eye(a.shape[0]), out)


@kernel
def all_finite(a: np.ndarray) -> bool:
    """Whether every entry of ``a`` is finite."""
    for v in a.ravel():
        if not math.isfinite(v):
            return False
    return True
