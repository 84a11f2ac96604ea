"""Rollouts of a policy on the stochastic plant (method section 8).

All rollouts advance together as one batch: ``x_{t+1} = f(x_t, clip(u_t)) + eta_t``,
``eta_t ~ N(0, Sigma_eta)`` from a seeded generator, starting at the fixed ``x0``; each is
scored with the cost ``J`` of method section 1 on the inputs actually applied (clipped).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from i2c_ros.solver.policy import Policy
from i2c_ros.tasks import Task


@dataclass(frozen=True)
class Rollouts:
    """States ``(N, H+1, nx)``, applied inputs ``(N, H, nu)``, costs ``(N,)``, gate flags."""

    states: np.ndarray
    inputs: np.ndarray
    costs: np.ndarray
    inside: np.ndarray

    def percentiles(self, *q: float) -> tuple[float, ...]:
        """Cost percentiles, e.g. ``percentiles(10, 90)``."""
        return tuple(float(v) for v in np.percentile(self.costs, q))


def _noise_factor(cov: np.ndarray) -> np.ndarray:
    lam, V = np.linalg.eigh(0.5 * (cov + cov.T))
    return V * np.sqrt(np.clip(lam, 0.0, None))


def rollout(task: Task, policy: Policy, n: int = 100, seed: int = 0,
            process_noise: np.ndarray | None = None, x0: np.ndarray | None = None,
            stochastic_policy: bool = False) -> Rollouts:
    """``n`` closed-loop rollouts of ``policy`` (mean inputs unless ``stochastic_policy``)."""
    if n < 1:
        raise ValueError(f'number of rollouts must be >= 1, got {n}')
    rng = np.random.default_rng(seed)
    H = min(task.horizon, policy.horizon)
    noise = task.process_noise if process_noise is None else np.asarray(process_noise)
    L = _noise_factor(np.asarray(noise, dtype=float))
    X = np.tile(np.asarray(task.x0 if x0 is None else x0, dtype=float), (n, 1))
    states = np.empty((n, H + 1, task.nx))
    inputs = np.empty((n, H, task.nu))
    inside = np.empty((n, H), dtype=bool)
    states[:, 0] = X
    for t in range(H):
        U, inside[:, t] = policy.mean_batch(t, X)
        if stochastic_policy:
            C = np.where(inside[:, t, None, None], policy.Sigma[t], policy.Su[t])
            U = U + np.einsum('bij,bj->bi', np.linalg.cholesky(C),
                              rng.standard_normal((n, task.nu)))
        U = task.clip(U)
        X = task.dynamics(X, U) + rng.standard_normal((n, task.nx)) @ L.T
        inputs[:, t] = U
        states[:, t + 1] = X
    return Rollouts(states, inputs, task.cost(states, inputs), inside)
