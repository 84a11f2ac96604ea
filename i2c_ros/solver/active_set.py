"""The active-set box prior on the inputs (docs/method.md, "Input bounds", rule ``active``).

The NUV box prior (:mod:`i2c_ros.solver.box_prior`) puts a factor on every input, and
inside the box that factor is centred on the current input with precision ``~gamma /
distance``: it holds interior inputs where they are. Here the factor is kept only where
the bound is active, as in a box QP's active set (Tassa, Mansard & Todorov 2014,
Algorithm 1): from the marginal ``N(m, V)`` of each input under the prior of the pass
(the previous iteration's posterior),

- ``a < m < b``: no factor, the input is free;
- ``m >= b`` (or ``m <= a``): the factor ``N(u; b, s)`` (or ``N(u; a, s)``) with the NUV
  variance of ``gamma |u - b|`` at that marginal, ``s = sqrt(V + (m - b)^2) / gamma``,
  ``gamma = alpha * weight`` (:func:`~i2c_ros.solver.box_prior.box_weights`); it tightens
  as the input approaches the bound.

The set is re-estimated each EM iteration. A pinned input whose cost pulls it inward ends
the pass just inside the bound and is free in the next one (a box QP's release on the
sign of the multiplier); one pulled outward ends just past it and stays pinned. The
factor enters the E-step as the NUV one does, one more observation after the cell's cost
update (:func:`~i2c_ros.solver.box_prior.box_update`); the controller is then clamped
(:func:`~i2c_ros.solver.clamp.clamp_policy`).
"""
from __future__ import annotations

import math

import numpy as np

from i2c_ros.numerics.jit import leaf
from i2c_ros.solver.box_prior import VARIANCE_FLOOR


@leaf
def active_factor(ms: np.ndarray, Ss: np.ndarray, nx: int, lo: np.ndarray, hi: np.ndarray,
                  weight: np.ndarray, alpha: float, mean: np.ndarray, var: np.ndarray) -> None:
    """The factor ``N(mean[t, i], var[t, i])`` of every input on or past a bound.

    ``var = inf`` (no factor) on the others. Same arguments as
    :func:`~i2c_ros.solver.box_prior.box_factor`: from the marginals of ``ms, Ss``, with
    the rule of the module docstring; no factor where ``weight[i]`` is 0.
    """
    H = ms.shape[0]
    for i in range(lo.shape[0]):
        gamma = alpha * weight[i]
        for t in range(H):
            mean[t, i] = 0.0
            var[t, i] = np.inf
            m = ms[t, nx + i]
            if gamma <= 0.0 or lo[i] < m < hi[i]:
                continue
            bound = hi[i] if m >= hi[i] else lo[i]
            V = max(Ss[t, nx + i, nx + i], 0.0)
            floor = VARIANCE_FLOOR * (hi[i] - lo[i]) * (hi[i] - lo[i])
            mean[t, i] = bound
            var[t, i] = max(math.sqrt(V + (m - bound) * (m - bound)) / gamma, floor)
