"""Time-varying LQR about a trajectory, the baselines' policy and result records.

The LQR feedback of T-PFC (Parunandi & Chakravorty 2019, "T-PFC: a trajectory-optimized
perturbation feedback control approach") and the policy read-out shared by all baselines
of the paper's Table 1 (method section 8).

Sign convention of :class:`~i2c_ros.solver.policy.Policy` (method section 2, "Controller"): the
feedback gain ``K`` enters as ``u = k + K x``, i.e. it is the *negative* of the usual LQR
gain. A baseline's nominal trajectory ``(x_ref, u_ref)`` and gains give
``k_t = u_ref,t - K_t x_ref,t``.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from i2c_ros.solver.policy import Policy
from i2c_ros.tasks.task import Task

NOMINAL_COV = 1e-6


def tvlqr(A: np.ndarray, B: np.ndarray, lxx: np.ndarray, luu: np.ndarray, lux: np.ndarray,
          lxx_T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Finite-horizon Riccati recursion on a linearisation ``dx' = A_t dx + B_t du``.

    Stage cost ``1/2 [dx; du]' [[lxx, lux'], [lux, luu]] [dx; du]``, terminal
    ``1/2 dx' lxx_T dx`` (for the baselines: the Gauss-Newton Hessians of ``J``, method
    section 1). Returns gains ``K (H, nu, nx)`` with ``du = K dx`` (the policy's sign) and
    the cost-to-go Hessians ``P (H+1, nx, nx)``::

        Quu = luu + B' P' B,  Qux = lux + B' P' A,  K = -Quu^-1 Qux,
        P   = lxx + A' P' A + Qux' K
    """
    H, nx, nu = B.shape[0], B.shape[1], B.shape[2]
    K = np.zeros((H, nu, nx))
    P = np.zeros((H + 1, nx, nx))
    P[H] = lxx_T
    for t in range(H - 1, -1, -1):
        Pn = P[t + 1]
        PB = Pn @ B[t]
        quu = luu[t] + B[t].T @ PB
        qux = lux[t] + PB.T @ A[t]
        K[t] = -np.linalg.solve(quu, qux)
        p = lxx[t] + A[t].T @ Pn @ A[t] + qux.T @ K[t]
        P[t] = 0.5 * (p + p.T)
    return K, P


def feedback_policy(task: Task, xs: np.ndarray, us: np.ndarray, K: np.ndarray,
                    Sigma: np.ndarray | None = None, Sx: np.ndarray | None = None,
                    Su: np.ndarray | None = None, cov: float = NOMINAL_COV) -> Policy:
    """Executable :class:`Policy` ``u = u_ref + K (x - x_ref)`` about a nominal trajectory.

    ``k_t = u_ref,t - K_t x_ref,t``; the marginals ``mx``, ``mu`` are the nominal
    trajectory and, unless given, ``Sx``, ``Su`` and ``Sigma`` are ``cov * I`` (a
    deterministic baseline has no distribution of its own); ``expert=False``.
    """
    H = us.shape[0]
    nx, nu = task.nx, task.nu
    mx = np.array(xs[:H], dtype=float)
    mu = np.array(us, dtype=float)
    k = mu - np.einsum('tij,tj->ti', K, mx)
    eye_u = np.broadcast_to(cov * np.eye(nu), (H, nu, nu)).copy()
    eye_x = np.broadcast_to(cov * np.eye(nx), (H, nx, nx)).copy()
    return Policy(K=np.array(K, dtype=float), k=k,
                  Sigma=eye_u.copy() if Sigma is None else np.array(Sigma, dtype=float),
                  mx=mx, Sx=eye_x if Sx is None else np.array(Sx, dtype=float),
                  mu=mu, Su=eye_u if Su is None else np.array(Su, dtype=float),
                  u_min=np.array(task.u_min, dtype=float),
                  u_max=np.array(task.u_max, dtype=float), expert=False)


def policy_rollout(task: Task, policy: Policy, x0: np.ndarray | None = None,
                   noise: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Closed-loop rollouts of a policy's (clipped) mean on the task's dynamics.

    ``x0`` ``(nx,)`` or ``(B, nx)``; ``noise`` optional additive process noise
    ``(B, H, nx)``. Returns states ``(B, H+1, nx)`` and applied inputs ``(B, H, nu)``
    (a leading axis of one for a single state and no noise).
    """
    X = np.atleast_2d(np.asarray(task.x0 if x0 is None else x0, dtype=float))
    if noise is not None and X.shape[0] == 1:
        X = np.repeat(X, noise.shape[0], axis=0)
    H = policy.horizon
    xs = np.empty((X.shape[0], H + 1, task.nx))
    us = np.empty((X.shape[0], H, task.nu))
    xs[:, 0] = X
    for t in range(H):
        u, _ = policy.mean_batch(t, xs[:, t])
        us[:, t] = np.clip(u, policy.u_min, policy.u_max)
        xs[:, t + 1] = task.dynamics(xs[:, t], us[:, t])
        if noise is not None:
            xs[:, t + 1] += noise[:, t]
    return xs, us


def deterministic_cost(task: Task, policy: Policy) -> tuple[float, np.ndarray, np.ndarray]:
    """Cost ``J`` of the noiseless closed-loop rollout from ``x0``, with its states and inputs."""
    xs, us = policy_rollout(task, policy)
    return float(task.cost(xs[0], us[0])), xs[0], us[0]


def upright_cosine(task: Task, xs: np.ndarray) -> float:
    """``cos(theta_H)`` of a trajectory's final state (``nan`` for tasks without a pole)."""
    if task.upright_index is None:
        return float('nan')
    return float(np.cos(xs[-1, task.upright_index]))


@dataclass
class BaselineResult:
    """Outcome of a baseline solver.

    ``xs (H+1, nx)``, ``us (H, nu)``: the nominal (deterministic) trajectory; ``cost`` its
    ``J``; ``cost_history`` one entry per iteration (the first is the initial guess where
    the solver has one); ``iterations``, ``converged``, ``wall_time`` (seconds);
    ``policy`` the executable controller; ``info`` solver-specific diagnostics.
    """

    name: str
    policy: Policy
    xs: np.ndarray
    us: np.ndarray
    cost: float
    cost_history: list[float]
    iterations: int
    converged: bool
    wall_time: float
    info: dict[str, object] = field(default_factory=dict)
