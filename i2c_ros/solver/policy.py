"""Time-varying linear-Gaussian controllers and the expert controller.

The controller of each cell is the conditional ``p(u | x)`` of the posterior joint
(method section 2, "Controller")::

    K_t = Sp_ux Sp_x^-1,  k_t = mp_u - K_t mp_x,  Sigma_{u|x,t} = Sp_u - K_t Sp_ux'

The expert controller (method section 4, the paper's section IV-A) applies it only inside
the ``p``-confidence region of the posterior state, and otherwise the open-loop input
marginal ``N(mp_u, Sp_u)``. The gate's region is the posterior state marginal (the
paper's) unless the policy carries another one (``gate_mean``, ``gate_inv``: the state
distribution the policy induces on the plant, :mod:`i2c_ros.solver.induced`); with
``per_trajectory`` the probability ``p`` is for a whole trajectory (union bound).
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np


def chi2_threshold(p: float, nx: int) -> float:
    """``chi2_{nx}^{-1}(p)``: the squared Mahalanobis radius of the ``p`` region."""
    if not 0.0 < p < 1.0:
        raise ValueError(f'gate probability p must be in (0, 1), got {p}')
    from scipy.special import gammaincinv

    return float(2.0 * gammaincinv(0.5 * nx, p))


@dataclass(frozen=True)
class Action:
    """One command: the input (clipped), its covariance and whether the gate was inside."""

    u: np.ndarray
    cov: np.ndarray
    inside: bool


@dataclass(frozen=True)
class Policy:
    """A time-varying linear-Gaussian policy ``u = k_t + K_t x``, optionally expert-gated.

    Arrays over the horizon ``H``: ``K (H, nu, nx)``, ``k (H, nu)``, ``Sigma (H, nu, nu)``
    (conditional input covariance), the posterior state marginal ``mx (H, nx)``,
    ``Sx (H, nx, nx)`` and input marginal ``mu (H, nu)``, ``Su (H, nu, nu)``. The gate's
    region: centre ``gate_mean (H, nx)`` and inverse covariance ``gate_inv (H, nx, nx)``
    when given, else ``mx`` and ``Sx_inv``; ``per_trajectory``: :meth:`gated` reads ``p``
    as the probability for the whole trajectory (per step ``1 - (1 - p) / H``).
    """

    K: np.ndarray
    k: np.ndarray
    Sigma: np.ndarray
    mx: np.ndarray
    Sx: np.ndarray
    mu: np.ndarray
    Su: np.ndarray
    u_min: np.ndarray
    u_max: np.ndarray
    expert: bool = False
    threshold: float = np.inf
    Sx_inv: np.ndarray | None = None
    gate_mean: np.ndarray | None = None
    gate_inv: np.ndarray | None = None
    per_trajectory: bool = False

    @property
    def horizon(self) -> int:
        """Number of time steps the policy covers."""
        return int(self.k.shape[0])

    def gated(self, expert: bool, p: float = 0.95) -> Policy:
        """The same controller with the expert gate on or off at probability ``p``."""
        nx = self.mx.shape[1]
        sx_inv = self.Sx_inv if self.Sx_inv is not None else np.linalg.inv(self.Sx)
        if self.per_trajectory:
            from i2c_ros.solver.induced import step_probability

            p = step_probability(p, self.horizon)
        return replace(self, expert=expert, threshold=chi2_threshold(p, nx), Sx_inv=sx_inv)

    def with_gate(self, mean: np.ndarray, cov: np.ndarray, per_trajectory: bool) -> Policy:
        """The same controller gated on ``N(mean_t, cov_t)`` (threshold unchanged)."""
        return replace(self, gate_mean=np.asarray(mean, dtype=float),
                       gate_inv=np.linalg.inv(cov), per_trajectory=bool(per_trajectory))

    def inside(self, t: int, x: np.ndarray) -> np.ndarray:
        """Whether states ``x (..., nx)`` lie in the gate region of step ``t``."""
        if not self.expert:
            return np.ones(x.shape[:-1], dtype=bool)
        centre = self.mx if self.gate_mean is None else self.gate_mean
        inv = self.gate_inv if self.gate_inv is not None else self.Sx_inv
        if inv is None:
            inv = np.linalg.inv(self.Sx)
        d = x - centre[t]
        dist: np.ndarray = np.einsum('...i,ij,...j->...', d, inv[t], d)
        return dist <= self.threshold

    def mean_batch(self, t: int, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Mean inputs (unclipped) and gate flags for a batch of states ``(B, nx)``."""
        fb = self.k[t] + x @ self.K[t].T
        inside = self.inside(t, x)
        u = np.where(inside[:, None], fb, self.mu[t])
        return u, inside

    def act(self, t: int, x: np.ndarray) -> Action:
        """The command for state ``x`` at step ``t`` (clamped to the horizon), clipped."""
        t = min(max(int(t), 0), self.horizon - 1)
        u, inside = self.mean_batch(t, np.asarray(x, dtype=float)[None, :])
        ok = bool(inside[0])
        cov = self.Sigma[t] if ok else self.Su[t]
        return Action(np.clip(u[0], self.u_min, self.u_max), cov, ok)
