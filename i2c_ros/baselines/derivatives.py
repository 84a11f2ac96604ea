"""Finite-difference derivatives of a :class:`~i2c_ros.tasks.Task` and its Gauss-Newton cost.

Shared by the baselines (method section 8). Everything is vectorised over the
horizon: the ``2 (nx + nu)`` central-difference perturbations of every time step go
through **one** call of the task's batched dynamics (or features).

Input limits: the task clips ``u`` inside its dynamics (method section 7), so a central
difference straddling a limit would see half the input gain. For inputs inside the box
the perturbations are therefore kept inside it (one-sided, inward differences at a
limit): the result is the Jacobian of the *unclipped* dynamics on the feasible set,
which is what a box-constrained optimiser needs. Inputs outside the box get plain
central differences (the clipped dynamics' true, zero, input gain).

Cost (method section 1): ``J = sum_t e_t' W e_t + e_H' Qf e_H`` with
``e_t = g(x_t, u_t) - z*``, ``g = [phi(x); u]``. Its Gauss-Newton quadratisation about a
trajectory keeps only the feature Jacobian ``Jg``: gradient ``2 Jg' W e`` and Hessian
``2 Jg' W Jg`` (the ``1/2 ds' H ds`` convention; the Hessian is exact for linear
features and always positive semi-definite).
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from i2c_ros.tasks.task import Task

DEFAULT_STEP = 5e-6


def rollout(task: Task, us: np.ndarray, x0: np.ndarray | None = None) -> np.ndarray:
    """Deterministic open-loop rollout ``(H+1, nx)`` of inputs ``us (H, nu)`` from ``x0``."""
    x = np.asarray(task.x0 if x0 is None else x0, dtype=float)
    xs = np.empty((us.shape[0] + 1, task.nx))
    xs[0] = x
    for t in range(us.shape[0]):
        xs[t + 1] = task.dynamics(xs[t][None, :], us[t][None, :])[0]
    return xs


def _steps(s: np.ndarray, step: float) -> np.ndarray:
    """Relative perturbation sizes ``step * max(1, |s|)``."""
    return step * np.maximum(1.0, np.abs(s))


def dynamics_jacobians(task: Task, xs: np.ndarray, us: np.ndarray,
                       step: float = DEFAULT_STEP) -> tuple[np.ndarray, np.ndarray]:
    """Jacobians ``A_t = df/dx`` ``(T, nx, nx)`` and ``B_t = df/du`` ``(T, nx, nu)``.

    Central differences about ``(xs[t], us[t])``, ``t < T = len(us)`` (``xs`` may hold one
    more, terminal, row); all ``2 T (nx + nu)`` perturbed points in one dynamics call.
    """
    nx, nu = task.nx, task.nu
    T = us.shape[0]
    n = nx + nu
    s = np.concatenate([xs[:T], us], axis=1)
    h = _steps(s, step)
    eye = np.eye(n)
    plus = s[:, None, :] + h[:, None, :] * eye[None]
    minus = s[:, None, :] - h[:, None, :] * eye[None]
    lo = np.concatenate([np.full(nx, -np.inf), task.u_min])
    hi = np.concatenate([np.full(nx, np.inf), task.u_max])
    inside = (s >= lo) & (s <= hi)
    diag_plus = np.where(inside, np.minimum(s + h, hi), s + h)
    diag_minus = np.where(inside, np.maximum(s - h, lo), s - h)
    idx = np.arange(n)
    plus[:, idx, idx] = diag_plus
    minus[:, idx, idx] = diag_minus
    pts = np.concatenate([plus, minus], axis=1).reshape(-1, n)
    f = task.dynamics(pts[:, :nx], pts[:, nx:]).reshape(T, 2, n, nx)
    width = diag_plus - diag_minus
    jac = (f[:, 0] - f[:, 1]) / width[:, :, None]
    jac = np.swapaxes(jac, 1, 2)
    return jac[:, :, :nx].copy(), jac[:, :, nx:].copy()


def feature_jacobian(fn: Callable[[np.ndarray], np.ndarray], xs: np.ndarray,
                     step: float = DEFAULT_STEP) -> np.ndarray:
    """Central-difference Jacobian ``(T, nf, nx)`` of batched features ``fn`` at ``xs (T, nx)``."""
    T, nx = xs.shape
    h = _steps(xs, step)
    eye = np.eye(nx)
    pts = np.concatenate([xs[:, None, :] + h[:, None, :] * eye[None],
                          xs[:, None, :] - h[:, None, :] * eye[None]], axis=1)
    f = fn(pts.reshape(-1, nx))
    f = f.reshape(T, 2, nx, -1)
    jac = (f[:, 0] - f[:, 1]) / (2.0 * h[:, :, None])
    return np.swapaxes(jac, 1, 2)


@dataclass(frozen=True)
class CostQuadratic:
    """Gauss-Newton quadratisation of ``J`` about a trajectory (``1/2 ds' H ds`` convention).

    Running terms over ``t < H``: ``lx (H, nx)``, ``lu (H, nu)``, ``lxx (H, nx, nx)``,
    ``luu (H, nu, nu)``, ``lux (H, nu, nx)``; terminal ``lx_T (nx,)``, ``lxx_T (nx, nx)``;
    ``cost`` is ``J`` of the trajectory itself.
    """

    lx: np.ndarray
    lu: np.ndarray
    lxx: np.ndarray
    luu: np.ndarray
    lux: np.ndarray
    lx_T: np.ndarray
    lxx_T: np.ndarray
    cost: float


def quadratize_cost(task: Task, xs: np.ndarray, us: np.ndarray,
                    step: float = DEFAULT_STEP) -> CostQuadratic:
    """Gauss-Newton gradient ``2 Jg' W e`` and Hessian ``2 Jg' W Jg`` (method section 1).

    ``xs (H+1, nx)``, ``us (H, nu)``; ``Jg = [[dphi/dx, 0], [0, I]]`` from
    :func:`feature_jacobian`, so the Hessian is the Gauss-Newton one of iLQR (Li & Todorov
    2004) and of the T-PFC feedback design.
    """
    H = us.shape[0]
    nx, nu, nphi = task.nx, task.nu, task.nphi
    W = task.W
    e = task.features(xs[:H], us) - task.z_target
    jg = np.zeros((H, task.nz, nx + nu))
    if nphi:
        jg[:, :nphi, :nx] = feature_jacobian(task.phi, xs[:H], step)
    jg[:, nphi:, nx:] = np.eye(nu)
    grad = 2.0 * np.einsum('tzi,zw,tw->ti', jg, W, e)
    hess = 2.0 * np.einsum('tzi,zw,twj->tij', jg, W, jg)
    eT = task.phi_T(xs[H][None, :])[0] - task.zT_target
    if task.nzT:
        jT = feature_jacobian(task.phi_T, xs[H][None, :], step)[0]
        lx_T = 2.0 * jT.T @ task.Qf @ eT
        lxx_T = 2.0 * jT.T @ task.Qf @ jT
    else:
        lx_T, lxx_T = np.zeros(nx), np.zeros((nx, nx))
    cost = float(np.einsum('ti,ij,tj->', e, W, e) + eT @ task.Qf @ eT)
    return CostQuadratic(
        lx=grad[:, :nx], lu=grad[:, nx:], lxx=hess[:, :nx, :nx], luu=hess[:, nx:, nx:],
        lux=hess[:, nx:, :nx], lx_T=lx_T, lxx_T=0.5 * (lxx_T + lxx_T.T), cost=cost)
