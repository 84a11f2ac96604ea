"""The NUV box prior on the inputs (docs/method.md, "Input bounds").

Keusch & Loeliger ("Half-space and box constraints as NUV priors: first results", 2021):
the box constraint ``a <= u <= b`` is the penalty ``gamma (|u - a| + |u - b| - (b - a))``,
zero inside the box and ``2 gamma`` per unit beyond it, and each absolute value is a
normal with unknown variance, ``gamma |y| = min_s gamma (y^2 / (2 s) + s / 2)``. So the
box is a product of two Gaussian factors, ``N(u; a, s_a) N(u; b, s_b)``, whose variances
the EM update re-estimates from the current marginal ``N(m, V)`` of ``u`` in closed form::

    s_a = sqrt(V + (m - a)^2) / gamma,   s_b = sqrt(V + (m - b)^2) / gamma

and whose product is one Gaussian factor ``N(u; mean, var)``, ``1 / var = 1/s_a + 1/s_b``,
``mean = var (a / s_a + b / s_b)``: inside the box it is centred on ``m`` (it holds the
input where it is), beyond a bound it pulls it back, the harder the closer the input is
to the bound. In the E-step the factor is one more observation of each input after the
cost update of its cell (:func:`box_update`), so an EM iteration stays one
forward-backward pass; :func:`box_factor` re-estimates it from the prior of the pass (the
previous iteration's posterior). ``gamma = alpha * weight``: the factor scales with the
cost likelihood (precision ``alpha W``), so that the penalty is ``4 weight`` per unit of
input beyond a bound in units of ``J`` whatever alpha has become.
"""
from __future__ import annotations

import math

import numpy as np

from i2c_ros.numerics.jit import leaf

VARIANCE_FLOOR = 1e-12
"""Smallest ``s_a``, ``s_b``, relative to the squared width of the box."""
NUV_TOLERANCE = 1e-2
"""How near a bound (a fraction of the box's width) the factor holds a saturated input:
the controller read-out clamps inputs this near (:func:`~i2c_ros.solver.clamp.clamp_policy`)."""


def box_weights(u_min: np.ndarray, u_max: np.ndarray, nuv_weight: float) -> np.ndarray:
    """``weight = nuv_weight / (4 (b - a))`` per input (0 where a bound is infinite).

    With ``gamma = alpha * weight`` the box penalty in units of ``J`` (``2 / alpha`` times
    the negative log factor) is ``nuv_weight / (b - a)`` per unit beyond a bound.
    """
    width = np.asarray(u_max, float) - np.asarray(u_min, float)
    finite = np.isfinite(width) & (width > 0)
    return np.where(finite, nuv_weight / (4.0 * np.where(finite, width, 1.0)), 0.0)


@leaf
def box_factor(ms: np.ndarray, Ss: np.ndarray, nx: int, lo: np.ndarray, hi: np.ndarray,
               weight: np.ndarray, alpha: float, mean: np.ndarray, var: np.ndarray) -> None:
    """The box factor ``N(mean[t, i], var[t, i])`` of every input from the marginals of ``ms, Ss``.

    The closed-form EM update of the module docstring with ``gamma = alpha * weight[i]``;
    ``var = inf`` (no factor) where ``weight[i]`` is 0 (an unbounded input).
    """
    H = ms.shape[0]
    nu = lo.shape[0]
    for i in range(nu):
        gamma = alpha * weight[i]
        for t in range(H):
            if gamma <= 0.0:
                mean[t, i] = 0.0
                var[t, i] = np.inf
                continue
            a, b = lo[i], hi[i]
            floor = VARIANCE_FLOOR * (b - a) * (b - a)
            m = ms[t, nx + i]
            V = max(Ss[t, nx + i, nx + i], 0.0)
            sa = max(math.sqrt(V + (m - a) * (m - a)) / gamma, floor)
            sb = max(math.sqrt(V + (m - b) * (m - b)) / gamma, floor)
            xi = 1.0 / sa + 1.0 / sb
            mean[t, i] = (a / sa + b / sb) / xi
            var[t, i] = 1.0 / xi


@leaf
def box_update(m: np.ndarray, S: np.ndarray, nx: int, mean: np.ndarray, var: np.ndarray,
               p: np.ndarray) -> None:
    """Condition the joint ``N(m, S)`` on the box factor ``N(u_i; mean[i], var[i])`` of each input.

    A scalar Kalman update per input (``h = e_{nx+i}``): ``p = S h``, ``d = S_jj + var``,
    ``m += p (mean - m_j) / d``, ``S -= p p' / d`` (symmetric by construction); ``p`` is
    scratch of length ``n``. Inputs with ``var = inf`` are skipped.
    """
    n = m.shape[0]
    for i in range(mean.shape[0]):
        if not var[i] < np.inf:
            continue
        j = nx + i
        for r in range(n):
            p[r] = S[r, j]
        d = p[j] + var[i]
        e = (mean[i] - m[j]) / d
        for r in range(n):
            m[r] += p[r] * e
        for r in range(n):
            pr = p[r] / d
            for c in range(n):
                S[r, c] -= pr * p[c]
