"""The controller clamped to the input bounds when it is read out (docs/method.md, "Input bounds").

As box-DDP does with its box QP (Tassa, Mansard & Todorov 2014, eq. 12): an input whose
posterior mean ``mp_u`` lies on or beyond a bound (within :data:`TOLERANCE` of the box's
width) is a clamped input: its feed-forward is the bound and its gain row is zero, so no
state deviation moves it, in particular not further out. The other inputs keep ``p(u|x)``
of their cell. The open-loop input marginal of the expert fallback, ``mu``, is clipped
to the box, so ``k_t + K_t mp_x = clip(mp_u)``: the feed-forward at the posterior state
respects the bounds.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from i2c_ros.solver.policy import Policy

TOLERANCE = 1e-4
"""An input within this fraction of the box's width of a bound counts as on it."""


def clamped_inputs(mu: np.ndarray, u_min: np.ndarray, u_max: np.ndarray,
                   tolerance: float = TOLERANCE) -> np.ndarray:
    """``(H, nu)`` mask of the inputs whose mean ``mu`` is on or beyond a bound."""
    width = np.where(np.isfinite(u_max - u_min), u_max - u_min, 0.0)
    return (mu >= u_max - tolerance * width) | (mu <= u_min + tolerance * width)


def clamp_policy(policy: Policy, tolerance: float = TOLERANCE) -> Policy:
    """``policy`` with clamped inputs fed forward at their bound with zero gain rows.

    ``tolerance``: as in :func:`clamped_inputs` (the ``nuv`` rule holds a saturated input
    within :data:`~i2c_ros.solver.box_prior.NUV_TOLERANCE` of its bound).
    """
    lo = np.broadcast_to(np.asarray(policy.u_min, float), policy.mu.shape[-1:])
    hi = np.broadcast_to(np.asarray(policy.u_max, float), policy.mu.shape[-1:])
    mu = np.clip(policy.mu, lo, hi)
    mask = clamped_inputs(policy.mu, lo, hi, tolerance)
    K = np.where(mask[:, :, None], 0.0, policy.K)
    k = mu - np.einsum('tij,tj->ti', K, policy.mx)
    return replace(policy, K=K, k=k, mu=mu)
