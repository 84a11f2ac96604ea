"""The cost cell of a linearisation with the model's exact Jacobian (method sections 2, 3, 5).

Linearised at the cell's mean ``m``, the features are affine in the joint ``s``:
``z = z(m) + J (s - m)`` with ``J = dz/ds`` (the model's ``features_jacobian`` and the
identity of ``u``). The cost observation ``Fa' z`` (with ``alpha W = Fa Fa'``, method
section 2, step 2) is then linear in ``s`` with unit noise on each of its ``r`` rows, and
conditioning on the rows one at a time is the same Gaussian update as conditioning on all
of them at once. :func:`sequential_cost_update` does that: per row ``h = Fa[:, c]' J``,
``p = S h``, ``d = 1 + h' p``, ``m += p (v - h' (m - m_0)) / d``, ``S -= p p' / d``. It
needs neither ``J S J'`` nor ``S J'`` (the moments :func:`feature_moments` would form)
nor an ``r x r`` factorisation, and every row of ``h`` from a selection factor is a
scaled row of ``J``, which for the built-in costs has one or a few nonzeros.
:func:`expected_cost_rows` is the M-step's expected cost under the same linearisation,
``tr(W (e e' + J S J'))``, summed over the nonzeros of ``W`` and ``J`` only.
"""
from __future__ import annotations

import math

import numpy as np

from i2c_ros.numerics.jit import leaf


@leaf
def row_pattern(J: np.ndarray, counts: np.ndarray, cols: np.ndarray) -> None:
    """The nonzero columns of each row of ``J``: ``cols[k, :counts[k]]``, in order."""
    for k in range(J.shape[0]):
        count = 0
        for j in range(J.shape[1]):
            if J[k, j] != 0.0:
                cols[k, count] = j
                count += 1
        counts[k] = count


@leaf
def sequential_cost_update(m: np.ndarray, S: np.ndarray, mz: np.ndarray, J: np.ndarray,
                           counts: np.ndarray, cols: np.ndarray, zstar: np.ndarray,
                           Fa: np.ndarray, sel: np.ndarray, m_out: np.ndarray,
                           S_out: np.ndarray, hcols: np.ndarray, work: np.ndarray) -> bool:
    """The cost update of a cell linearised at ``m`` (``z(m) = mz``, ``dz/ds = J``).

    The rows of the observation ``Fa' z`` one at a time (module docstring); ``counts``,
    ``cols`` from :func:`row_pattern` of ``J``; ``hcols``: an integer scratch of ``n``.
    With a selection factor (``sel[0] >= 0``, :func:`i2c_ros.solver.cells.selection`)
    row ``c`` is ``Fa[sel[c], c]`` times row ``sel[c]`` of ``J``; else it is formed
    densely. ``S_out`` stays exactly symmetric
    (each downdate ``p_i p_j`` is the same product on both sides). False if a row's
    ``1 + h' S h`` is not positive, which an ``S`` that is far from positive
    semi-definite gives (these are the pivots of the batch update's ``I + H S H'``, whose
    factorisation fails in the same case); a mildly indefinite ``S`` can pass, as in the
    batch update. ``m_out`` may be ``m``.
    """
    n = m.shape[0]
    nz, r = Fa.shape
    h = work[0, :n]
    p = work[1, :n]
    dm = work[2, :n]
    for i in range(n):
        dm[i] = 0.0
        for j in range(n):
            S_out[i, j] = 0.5 * (S[i, j] + S[j, i])
    selected = r > 0 and sel[0] >= 0
    for c in range(r):
        count = 0
        v = 0.0
        if selected:
            kc = sel[c]
            fc = Fa[kc, c]
            count = counts[kc]
            for q in range(count):
                hcols[q] = cols[kc, q]
                h[q] = fc * J[kc, cols[kc, q]]
            v = fc * (zstar[kc] - mz[kc])
        else:
            for j in range(n):
                s = 0.0
                for k in range(nz):
                    s += Fa[k, c] * J[k, j]
                if s != 0.0:
                    hcols[count] = j
                    h[count] = s
                    count += 1
            for k in range(nz):
                v += Fa[k, c] * (zstar[k] - mz[k])
        if count == 0:
            continue
        f0 = h[0]
        src = S_out[hcols[0]]
        for i in range(n):
            p[i] = f0 * src[i]
        for q in range(1, count):
            f = h[q]
            src = S_out[hcols[q]]
            for i in range(n):
                p[i] += f * src[i]
        d = 1.0
        for q in range(count):
            j = hcols[q]
            d += h[q] * p[j]
            v -= h[q] * dm[j]
        if not d > 0.0:
            return False
        g = v / d
        scale = 1.0 / math.sqrt(d)
        for i in range(n):
            dm[i] += p[i] * g
            p[i] *= scale
        for i in range(n):
            pi = p[i]
            row = S_out[i]
            for j in range(n):
                row[j] -= pi * p[j]
    for i in range(n):
        m_out[i] = m[i] + dm[i]
    return True


@leaf
def expected_cost_rows(mz: np.ndarray, J: np.ndarray, counts: np.ndarray, cols: np.ndarray,
                       S: np.ndarray, W: np.ndarray, zstar: np.ndarray) -> float:
    """``tr(W E[(z - z*)(z - z*)'])`` for ``z = z(m) + J (s - m)``, ``s ~ N(m, S)`` (section 5).

    ``= sum_ab W_ab (e_a e_b + J_a S J_b')`` with ``e = z(m) - z*``, over the nonzeros of
    ``W`` (the diagonal, for the built-in costs) and of the rows of ``J`` (``counts``,
    ``cols`` from :func:`row_pattern`).
    """
    nz = mz.shape[0]
    total = 0.0
    for a in range(nz):
        ea = mz[a] - zstar[a]
        for b in range(nz):
            w = W[a, b]
            if w != 0.0:
                cov = 0.0
                for qa in range(counts[a]):
                    ja = cols[a, qa]
                    s = 0.0
                    for qb in range(counts[b]):
                        jb = cols[b, qb]
                        s += S[ja, jb] * J[b, jb]
                    cov += J[a, ja] * s
                total += w * (ea * (mz[b] - zstar[b]) + cov)
    return total
