"""Small dense linear algebra for the compiled per-step kernels.

The matrices of one i2c cell are tiny (``n = nx + nu`` of 3 to 50), where hand-written
loops beat a LAPACK or BLAS call's overhead and its temporaries; every kernel here is
numba-compiled (``nogil``, cached, :mod:`i2c_ros.numerics.jit`), writes into buffers given by the
caller instead of allocating, and reports a non-positive-definite matrix through its
return value instead of raising (method section 2 asks for symmetrised,
positive-definite covariances; :func:`floored_cholesky` repairs one that rounding made
singular). Arguments may be views (``a[:k, :k]`` of a larger work buffer): only their
shapes count.

The solver's per-cell kernels solve with right-hand sides stored one unknown per row
(:func:`lower_solve_rows`, :func:`upper_solve_rows`), so that every inner loop runs along
a contiguous row and is vectorised, and form products four sums at a time
(:func:`mul_abt`); each entry is computed with the same operations in the same order as
by :func:`cho_solve_right` or a plain dot product (the same numbers, to the bit).
:func:`matrix` gives such kernels C-contiguous matrices over a flat work buffer.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from i2c_ros.numerics.jit import inline, kernel, leaf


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


FLOOR_LEVELS = (1e-12, 1e-10, 1e-8, 1e-6)
"""Relative sizes of the diagonal floors :func:`floored_cholesky` tries, smallest first."""


@leaf
def add_floor(a: np.ndarray, level: float) -> bool:
    """In place ``a_ii += level (|a_ii| + tr|a| / n)``; False if ``a``'s diagonal is all zero.

    A diagonal load scaled by each variance and by the mean variance, so that a zero
    variance (a direction the model has made exactly deterministic) gets one too.
    """
    n = a.shape[0]
    mean = 0.0
    for i in range(n):
        mean += abs(a[i, i])
    mean /= max(n, 1)
    if not mean > 0.0:
        return False
    for i in range(n):
        a[i, i] += level * (abs(a[i, i]) + mean)
    return True


FLOOR_ATTEMPTS = len(FLOOR_LEVELS) + 1


@leaf
def floor_for(a: np.ndarray, attempt: int) -> bool:
    """Before ``attempt`` of a step on covariance ``a`` (0: as it is), its diagonal floor.

    Attempt ``k`` in ``1 .. FLOOR_ATTEMPTS - 1`` adds ``FLOOR_LEVELS[k - 1]`` to ``a`` in
    place (:func:`add_floor`): a covariance that rounding left numerically singular or
    slightly indefinite is repaired with the smallest floor the step accepts. False when
    no floor is left (or ``a`` is zero).
    """
    if attempt == 0:
        return True
    if attempt >= FLOOR_ATTEMPTS:
        return False
    return add_floor(a, FLOOR_LEVELS[attempt - 1])


SCREEN = 1e-6
"""Smallest relative pivot ``L_ii^2 / a_ii`` below which :func:`conditioned` estimates the
condition number (above it, a matrix is far from singular)."""


@leaf
def inverse_condition(a: np.ndarray, low: np.ndarray, y: np.ndarray) -> float:
    """An estimate of ``1 / cond(C)``, ``C`` the correlation matrix of ``a = L L'``.

    ``C = D^-1 a D^-1`` with ``D = diag(sqrt(a_ii))``: the condition number that rounding
    in sums and differences of covariance entries sees, whatever the units of the
    coordinates. ``lambda_max(C)`` lies in ``[1, n]`` (taken as 1) and ``lambda_min(C)`` is
    ``|x| / |C^-1 x|`` after two steps of inverse iteration from ``x = (+-1)``
    (``C^-1 = D (L L')^-1 D``), which finds a direction that ``a`` has nearly lost, the
    case this is for. ``y``: scratch of ``2n``; ``O(n^2)``.
    """
    n = low.shape[0]
    d = y[n:2 * n]
    for i in range(n):
        d[i] = math.sqrt(a[i, i])
        y[i] = 1.0 if i % 2 == 0 else -1.0
    xx = float(n)
    yy = 0.0
    for step in range(2):
        if step > 0:
            scale = math.sqrt(xx / yy)
            for i in range(n):
                y[i] *= scale
        for i in range(n):  # y <- L^-1 D y
            s = y[i] * d[i]
            for k in range(i):
                s -= low[i, k] * y[k]
            y[i] = s / low[i, i]
        yy = 0.0
        for i in range(n - 1, -1, -1):  # y <- D L^-T y
            s = y[i]
            for k in range(i + 1, n):
                s -= low[k, i] * y[k]
            y[i] = s / low[i, i]
        for i in range(n):
            y[i] *= d[i]
            yy += y[i] * y[i]
        if not (yy > 0.0 and math.isfinite(yy)):
            return 0.0
    return math.sqrt(xx / yy)


@leaf
def floored_cholesky(a: np.ndarray, out: np.ndarray, ratio: float = 0.0,
                     y: np.ndarray | None = None) -> bool:
    """Cholesky factor of ``a`` into ``out``, repairing ``a`` in place where it fails.

    For a covariance that should be positive semi-definite but that rounding or a model
    made numerically singular or slightly indefinite: ``a`` gets the smallest diagonal
    floor of :data:`FLOOR_LEVELS` (:func:`add_floor`) with which it factors and, with
    ``ratio > 0`` (``y`` a scratch of ``2n``), passes :func:`conditioned` (an estimated
    inverse condition number of its correlation matrix of at least ``ratio``): the same
    matrix as a tiny extra noise in the directions it lacks. A
    matrix that passes as it is is left untouched (the same numbers as :func:`cholesky`).
    False if no floor helps. ``out`` must not be ``a``.
    """
    if cholesky(a, out) and conditioned(a, out, ratio, y):
        return True
    for attempt in range(1, FLOOR_ATTEMPTS):
        if not floor_for(a, attempt):
            return False
        if cholesky(a, out) and conditioned(a, out, ratio, y):
            return True
    return False


@leaf
def conditioned(a: np.ndarray, low: np.ndarray, ratio: float, y: np.ndarray | None) -> bool:
    """Whether ``a = L L'`` passes :func:`floored_cholesky`'s condition test (none: True).

    Two parts, both at ``ratio``. Scale: every variance ``a_ii`` is at least ``ratio``
    times the mean variance (a coordinate the model has made deterministic, such as a
    velocity held at its bound, is not, and a gain divided by it is rounding over
    rounding). Correlation: every relative pivot ``L_ii^2 / a_ii`` (the share of
    coordinate ``i``'s variance that the earlier ones leave unexplained, at least
    ``lambda_min`` of the correlation matrix) at least :data:`SCREEN` passes at once;
    else the estimate :func:`inverse_condition` must be at least ``ratio``.
    """
    if ratio <= 0.0 or y is None:
        return True
    n = a.shape[0]
    total = 0.0
    for i in range(n):
        total += a[i, i]
    smallest = ratio * total / n
    correlated = False
    for i in range(n):
        if a[i, i] < smallest:
            return False
        correlated = correlated or low[i, i] * low[i, i] < SCREEN * a[i, i]
    return not correlated or inverse_condition(a, low, y) >= ratio


def _c_matrix_intrinsic() -> Any:
    """``c_matrix(flat, rows, cols)``: a C-contiguous 2-D view of a 1-D C array, no call.

    Numba's ``reshape`` goes through a runtime helper (about 15 ns a view, a few views
    per kernel call); this builds the view's shape and strides in line.
    """
    from numba.core import types
    from numba.core.imputils import impl_ret_borrowed
    from numba.extending import intrinsic
    from numba.np.arrayobj import make_array, populate_array

    @intrinsic
    def c_matrix(typingctx: Any, flat: Any, rows: Any, cols: Any) -> Any:
        if not isinstance(flat, types.Array) or flat.ndim != 1 or flat.layout != 'C':
            return None  # only a C-contiguous vector has the strides built below
        result = types.Array(flat.dtype, 2, 'C')

        def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
            source = make_array(signature.args[0])(context, builder, value=args[0])
            view = make_array(result)(context, builder)
            intp = context.get_value_type(types.intp)
            r = context.cast(builder, args[1], signature.args[1], types.intp)
            c = context.cast(builder, args[2], signature.args[2], types.intp)
            item = intp(context.get_abi_sizeof(context.get_data_type(flat.dtype)))
            populate_array(view, data=source.data, shape=[r, c],
                           strides=[builder.mul(c, item), item], itemsize=item,
                           meminfo=source.meminfo, parent=source.parent)
            return impl_ret_borrowed(context, builder, result, view._getvalue())

        return result(flat, rows, cols), codegen

    return c_matrix


c_matrix = _c_matrix_intrinsic()


@inline
def matrix(work: np.ndarray, slot: int, rows: int, cols: int) -> np.ndarray:
    """A C-contiguous ``(rows, cols)`` view of row ``slot`` of the 2-D buffer ``work``."""
    flat = work[slot]
    if rows * cols > flat.shape[0]:
        raise ValueError('work slot too small')
    return c_matrix(flat, rows, cols)


@inline
def lower_solve_rows(low: np.ndarray, x: np.ndarray) -> None:
    """In place ``X <- L^-1 X`` for ``X (n, m)``: forward substitution, one row per unknown.

    With ``X = B'`` on entry, ``X = (B L^-T)'`` on return: :func:`lower_solve_right`
    transposed, with its operations in its order.
    """
    n, m = x.shape
    for i in range(n):
        d = low[i, i]
        for r in range(m):
            x[i, r] = x[i, r] / d
        for k in range(i + 1, n):
            f = low[k, i]
            for r in range(m):
                x[k, r] -= f * x[i, r]


@inline
def upper_solve_rows(low: np.ndarray, x: np.ndarray) -> None:
    """In place ``X <- L^-T X`` for ``X (n, m)``: back substitution, one row per unknown.

    After :func:`lower_solve_rows`, ``X' = B' (L L')^-1``: the transpose of
    :func:`cho_solve_right`, with its operations in its order.
    """
    n, m = x.shape
    for i in range(n - 1, -1, -1):
        for k in range(i + 1, n):
            f = low[k, i]
            for r in range(m):
                x[i, r] -= f * x[k, r]
        d = low[i, i]
        for r in range(m):
            x[i, r] = x[i, r] / d


@inline
def mul_abt(a: np.ndarray, b: np.ndarray, out: np.ndarray, upper: bool) -> None:
    """``out = A B'`` (``upper``: only ``j >= i``), four output columns at a time.

    Each entry is the plain sum ``sum_k a[i, k] b[j, k]`` in the order of ``k``; four
    independent sums share the loads of row ``i`` and run side by side in the CPU.
    """
    rows, inner = a.shape
    cols = b.shape[0]
    for i in range(rows):
        j = i if upper else 0
        while j + 3 < cols:
            s0 = 0.0
            s1 = 0.0
            s2 = 0.0
            s3 = 0.0
            for k in range(inner):
                x = a[i, k]
                s0 += x * b[j, k]
                s1 += x * b[j + 1, k]
                s2 += x * b[j + 2, k]
                s3 += x * b[j + 3, k]
            out[i, j] = s0
            out[i, j + 1] = s1
            out[i, j + 2] = s2
            out[i, j + 3] = s3
            j += 4
        while j < cols:
            s = 0.0
            for k in range(inner):
                s += a[i, k] * b[j, k]
            out[i, j] = s
            j += 1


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
