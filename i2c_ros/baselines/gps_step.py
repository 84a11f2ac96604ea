"""Step-size adaptation of the GPS baseline: predicted against actual improvement.

Method section 8 (the (S, FB) baseline). Levine & Abbeel 2014 ("Learning neural network
policies with guided policy search under unknown dynamics", NIPS) adapt the KL step
``epsilon`` of every iteration by comparing the predicted with the actual improvement, and
so does the GPS code base of Levine's group (rll.berkeley.edu/gps, 2016: the
trajectory-optimisation algorithm's ``_stepadjust`` and ``_set_new_mult``): ``epsilon_i =
base * m_i`` and, after a step with model-predicted improvement ``pred`` and actual
improvement ``act``, the improvement is modelled as quadratic in the step,
``I(KL) = (pred / KL) KL + ((act - pred) / KL^2) KL^2``, whose maximiser is the step
times ``pred / (2 (pred - act))``. That factor, clipped to ``[0.1, 5]`` (``max(1e-4,
pred - act)`` in the denominator), multiplies ``m``, and ``m`` stays in ``[0.01, 10]``;
``m_0 = 1`` and ``base = 0.2 H`` (the code's ``kl_step = 0.2`` per time step, whose KL
bound is ``kl_step * step_mult * T``). A step that did better than predicted thus grows
the next one (up to 5x); one that made things worse shrinks it tenfold.

Here ``pred`` is the improvement of the objective on the local linear-Gaussian model
(the cost's Gauss-Newton quadratisation and the linearised dynamics the step was
computed on, "Laplace" estimates as in the code base's ``estimate_cost``) and ``act``
that of the objective the optimiser reports, the cubature ``E[J]`` of the trajectory
distribution re-propagated through the nonlinear dynamics. Both include the
maximum-entropy term ``-nu sum_t H(p(u_t|x_t))`` that the step optimises (for ``nu = 0``
they are the code base's cost-only figures).
"""
from __future__ import annotations

import numpy as np

from i2c_ros.baselines.derivatives import CostQuadratic

KL_STEP = 0.2
"""Base KL step per time step (the GPS code's default ``kl_step``)."""
STEP_MULT_BOUNDS = (0.01, 10.0)
"""Bounds of the step multiplier ``m`` (the code's ``min_step_mult``, ``max_step_mult``)."""
CHANGE_BOUNDS = (0.1, 5.0)
"""Bounds of one iteration's change of ``m`` (the code's clip of ``new_mult``)."""
MIN_GAP = 1e-4
"""Floor of ``pred - act`` in the multiplier's denominator (the code's)."""


def laplace_cost(cq: CostQuadratic, ref_x: np.ndarray, ref_u: np.ndarray, K: np.ndarray,
                 k: np.ndarray, C: np.ndarray, mu_x: np.ndarray, S_x: np.ndarray) -> float:
    """``E[J]`` on the cost quadratisation ``cq`` about ``(ref_x, ref_u)`` (``1/2`` convention).

    For the controller ``(K, k, C)`` with state marginals ``N(mu_x, S_x)`` (``H+1`` rows):
    ``J(ref) + sum_t [g' d + 1/2 d' H d + 1/2 tr(H S_s)]`` plus the terminal terms, with
    ``d = mu_s - ref_s`` and the joint ``S_s = [[S_x, S_x K'], [K S_x, K S_x K' + C]]``.
    """
    H = k.shape[0]
    mu_u = np.einsum('tij,tj->ti', K, mu_x[:H]) + k
    dx, du = mu_x[:H] - ref_x[:H], mu_u - ref_u
    Sx = S_x[:H]
    KSx = np.einsum('tij,tjk->tik', K, Sx)
    Su = np.einsum('tik,tjk->tij', KSx, K) + C
    linear = np.sum(cq.lx * dx) + np.sum(cq.lu * du)
    quad = (np.einsum('ti,tij,tj->', dx, cq.lxx, dx) + 2.0 * np.einsum('ti,tij,tj->', du,
                                                                        cq.lux, dx)
            + np.einsum('ti,tij,tj->', du, cq.luu, du))
    spread = (np.einsum('tij,tji->', cq.lxx, Sx) + 2.0 * np.einsum('tij,tji->', cq.lux,
                                                                    np.swapaxes(KSx, 1, 2))
              + np.einsum('tij,tji->', cq.luu, Su))
    dT = mu_x[H] - ref_x[H]
    terminal = cq.lx_T @ dT + 0.5 * dT @ cq.lxx_T @ dT + 0.5 * np.trace(cq.lxx_T @ S_x[H])
    return float(cq.cost + linear + 0.5 * quad + 0.5 * spread + terminal)


def entropy(C: np.ndarray) -> float:
    """``sum_t H(N(., C_t))``, the controller's part of the trajectory entropy (nats)."""
    nu = C.shape[-1]
    return float(0.5 * np.sum(np.linalg.slogdet(C)[1] + nu * np.log(2.0 * np.pi * np.e)))


def step_multiplier(predicted: float, actual: float, mult: float,
                    bounds: tuple[float, float] = STEP_MULT_BOUNDS,
                    change: tuple[float, float] = CHANGE_BOUNDS) -> float:
    """The next step multiplier after improvements ``predicted`` and ``actual`` (module doc).

    ``mult * clip(predicted / (2 max(MIN_GAP, predicted - actual)), *change)``, clipped
    to ``bounds``. A non-finite ratio (``predicted`` not finite) counts as the smallest
    change.
    """
    ratio = predicted / (2.0 * max(MIN_GAP, predicted - actual))
    if not np.isfinite(ratio):
        ratio = change[0]
    ratio = min(max(ratio, change[0]), change[1])
    return float(min(max(mult * ratio, bounds[0]), bounds[1]))
