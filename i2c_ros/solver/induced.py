"""The state distribution a policy induces on the plant: the region of the expert gate.

The expert controller of the paper (section IV-A; method section 4) applies the local
linear law ``u = k_t + K_t x`` where "the local controller applies", ``p(x_t = x)``, read
as the ``p``-confidence region of a Gaussian over ``x_t``. The paper takes the posterior's
state marginal ``N(mp_x, Sp_x)``. Under certainty equivalence that posterior holds no
process noise and is about ten times narrower than the plant's per-step noise, so
executed on the noisy plant the gate is almost always "outside" and falls back to the
open-loop inputs (docs/design.md, "The expert gate under certainty equivalence").

The region where the local controller is used by the plant is the distribution of
states the closed loop visits under the plant's noise. :func:`induced_states` predicts it
with the method's own approximate inference (spherical cubature, method section 3)::

    x_0 ~ N(x0, Sigma_x0)
    x_{t+1} = f(x_t, clip(k_t + K_t x_t)) + eta_t,   eta_t ~ N(0, Sigma_eta)

moment-matched at every step (the plant noise ``Sigma_eta`` is the task's
``process_noise``, known to the planner also when it plans under CE). The gate of step
``t`` is then ``N(m_t, S_t + Sp_x(t))``: the induced distribution widened by the
posterior's own uncertainty about the state trajectory.

:func:`step_probability` turns a probability ``p`` for the whole trajectory into the
per-step probability of the union bound: the chance that a trajectory of the induced
distribution leaves the gate at some step is at most ``H (1 - p_step) = 1 - p``.
"""
from __future__ import annotations

from collections.abc import Callable

import numpy as np

from i2c_ros.inference.cubature import cubature_points
from i2c_ros.numerics.jit import entry
from i2c_ros.tasks.model import DYNAMICS_TYPE

Array = np.ndarray


def step_probability(p: float, horizon: int) -> float:
    """Per-step gate probability for a trajectory-level ``p`` (union bound over ``H``)."""
    if not 0.0 < p < 1.0:
        raise ValueError(f'gate probability p must be in (0, 1), got {p}')
    return 1.0 - (1.0 - p) / max(int(horizon), 1)


def induced_states(dynamics: Callable[[Array, Array], Array], clip: Callable[[Array], Array],
                   K: Array, k: Array, x0: Array, x0_cov: Array, noise: Array
                   ) -> tuple[Array, Array]:
    """Means ``(H, nx)`` and covariances ``(H, nx, nx)`` of the closed-loop states.

    Spherical cubature (method section 3: ``2 nx`` points ``m +- sqrt(nx) L e_i``, equal
    weights) through the batch ``dynamics`` with the clipped linear law of each step; the
    plant noise ``noise`` is added after every step. Entry ``t`` is the distribution of
    ``x_t`` (entry 0 is ``N(x0, x0_cov)``).
    """
    H, _, nx = K.shape
    m = np.asarray(x0, dtype=float).copy()
    C = np.asarray(x0_cov, dtype=float).copy()
    noise = np.asarray(noise, dtype=float)
    means, covs = np.empty((H, nx)), np.empty((H, nx, nx))
    scale = np.sqrt(nx)
    jitter = 1e-12 * np.eye(nx)
    for t in range(H):
        means[t], covs[t] = m, C
        L = np.linalg.cholesky(C + jitter * max(1.0, float(np.trace(C))))
        pts = np.concatenate([m + scale * L.T, m - scale * L.T])
        y = dynamics(pts, clip(k[t] + pts @ K[t].T))
        m = y.mean(axis=0)
        d = y - m
        C = d.T @ d / y.shape[0] + noise
        C = 0.5 * (C + C.T)
    return means, covs


@entry(DYNAMICS_TYPE)
def induced_compiled(dynamics: Callable[[Array, Array, Array, Array], None], params: Array,
                     K: Array, k: Array, x0: Array, x0_cov: Array, noise: Array,
                     u_min: Array, u_max: Array, means: Array, covs: Array) -> bool:
    """:func:`induced_states` through a compiled model's dynamics, into ``means, covs``.

    The same cubature and moments, without a Python call per step (a replan of the
    cartpole propagates 500 steps). False if a covariance loses positive definiteness.
    """
    H, nu, nx = K.shape
    npt = 2 * nx
    pts = np.empty((npt, nx))
    u = np.empty((npt, nu))
    y = np.empty((npt, nx))
    low = np.empty((nx, nx))
    a = np.empty((nx, nx))
    wm = np.empty(npt)
    wc = np.empty(npt)
    m = x0.copy()
    C = x0_cov.copy()
    for t in range(H):
        means[t] = m
        covs[t] = C
        trace = 0.0
        for i in range(nx):
            trace += C[i, i]
        for i in range(nx):
            for j in range(nx):
                a[i, j] = C[i, j]
            a[i, i] += 1e-12 * max(1.0, trace)
        if not cubature_points(m, a, pts, wm, wc, low):
            return False
        for b in range(npt):
            for i in range(nu):
                s = k[t, i]
                for j in range(nx):
                    s += K[t, i, j] * pts[b, j]
                u[b, i] = min(max(s, u_min[i]), u_max[i])
        dynamics(params, pts, u, y)
        for i in range(nx):
            s = 0.0
            for b in range(npt):
                s += y[b, i]
            m[i] = s / npt
        for i in range(nx):
            for j in range(i, nx):
                s = 0.0
                for b in range(npt):
                    s += (y[b, i] - m[i]) * (y[b, j] - m[j])
                v = s / npt + 0.5 * (noise[i, j] + noise[j, i])
                C[i, j] = v
                C[j, i] = v
    return True
