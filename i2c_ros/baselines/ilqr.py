"""iLQR with box-limited inputs: the (CE, FB) baseline of the paper's Table 1.

Method section 8; Li & Todorov 2004 (iLQR, Gauss-Newton DDP) with the
control-limited DDP of Tassa, Mansard & Todorov 2014 ("Control-limited differential
dynamic programming", ICRA): **box-DDP**, not simple clamping. Per time step the
feed-forward term solves the box QP (their eq. 11)::

    k = argmin_{u_min - u <= dk <= u_max - u}  1/2 dk' Quu dk + dk' Qu

by projected Newton (their Algorithm 1, :func:`box_qp`), and the feedback gain keeps only
the free directions, ``K_f = -Quu_ff^-1 Qux_f``, ``K_c = 0`` for clamped inputs (eq. 12).

Cost: the task's ``J`` (method section 1) with Gauss-Newton Hessians ``2 Jg' W Jg``
(:mod:`derivatives`). Regularisation: Levenberg-Marquardt on the value Hessian
(Tassa, Erez & Todorov 2012, "Synthesis and stabilization of complex behaviors through
online trajectory optimization", eqs. 10a-b and the ``mu`` / ``dmu`` schedule of their
section II-F): ``Quu = luu + B' (V' + mu I) B``, ``Qux = lux + B' (V' + mu I) A``, ``mu``
raised on a failed backward pass or line search and lowered after a success. Line search:
backtracking over ``alpha = 10^linspace(0, -3, 11)`` on the forward rollout
``u = clip(u + alpha k + K (x_new - x))``, accepting the largest ``alpha`` whose actual
over expected reduction exceeds ``z_min`` (all candidates rolled out in one batched call).
Convergence: relative cost improvement below ``tol``, or a vanishing feed-forward step.
Initialisation: the task's ``input_prior_mean`` (as i2c).

``limits='clamp'`` is the naive alternative Tassa et al. compare against: the backward
pass ignores the box (the unconstrained ``k = -Quu^-1 Qu``, ``K = -Quu^-1 Qux``) and only
the forward rollout clamps, so a saturated input keeps a gain that pushes it further out.
"""
from __future__ import annotations

import time

import numpy as np
from scipy.linalg import cho_factor, cho_solve

from i2c_ros.baselines.derivatives import dynamics_jacobians, quadratize_cost, rollout
from i2c_ros.baselines.lqr import BaselineResult, feedback_policy
from i2c_ros.tasks.task import Task

ALPHAS = 10.0 ** np.linspace(0.0, -3.0, 11)
LIMITS = ('box', 'clamp')
"""How the input box enters: box-QP in the backward pass, or only the forward pass's clamp."""


def box_qp(H: np.ndarray, g: np.ndarray, lower: np.ndarray, upper: np.ndarray,
           x0: np.ndarray | None = None, max_iter: int = 100, min_grad: float = 1e-8,
           min_rel_improve: float = 1e-8, step_dec: float = 0.6, min_step: float = 1e-22,
           armijo: float = 0.1) -> tuple[np.ndarray, int, np.ndarray, tuple | None]:
    """Projected-Newton solution of ``min 1/2 x'Hx + g'x`` s.t. ``lower <= x <= upper``.

    Tassa, Mansard & Todorov 2014, Algorithm 1. Returns ``(x, status, free, factor)``:
    ``status`` < 0 if the free block of ``H`` is not positive definite, 0 if the iteration
    limit was hit, > 0 on convergence (1 no descent, 2 step too small, 4 small
    improvement, 5 small gradient, 6 all clamped); ``free`` the mask of unclamped
    dimensions; ``factor`` the Cholesky factor of ``H[free, free]`` (``None`` if none).
    """
    n = g.shape[0]
    x = np.zeros(n) if x0 is None else np.clip(np.asarray(x0, dtype=float), lower, upper)
    value = x @ g + 0.5 * x @ H @ x
    clamped = np.zeros(n, dtype=bool)
    free = np.ones(n, dtype=bool)
    factor = None
    status = 0
    for it in range(max_iter):
        grad = g + H @ x
        old_clamped = clamped
        clamped = ((x == lower) & (grad > 0)) | ((x == upper) & (grad < 0))
        free = ~clamped
        if clamped.all():
            status = 6
            factor = None
            break
        if it == 0 or np.any(old_clamped != clamped) or factor is None:
            try:
                factor = cho_factor(H[np.ix_(free, free)])
            except np.linalg.LinAlgError:
                return x, -1, free, None
        if np.linalg.norm(grad[free]) < min_grad:
            status = 5
            break
        grad_clamped = g + H @ (x * clamped)
        search = np.zeros(n)
        search[free] = -cho_solve(factor, grad_clamped[free]) - x[free]
        sdotg = search @ grad
        if sdotg >= 0:
            status = 1
            break
        step = 1.0
        xc = np.clip(x + step * search, lower, upper)
        vc = xc @ g + 0.5 * xc @ H @ xc
        while (vc - value) / (step * sdotg) < armijo:
            step *= step_dec
            xc = np.clip(x + step * search, lower, upper)
            vc = xc @ g + 0.5 * xc @ H @ xc
            if step < min_step:
                status = 2
                break
        if status == 2:
            break
        improved = value - vc
        x, value = xc, vc
        if improved < min_rel_improve * abs(value):
            status = 4
            break
    return x, status, free, factor


def _backward(A: np.ndarray, B: np.ndarray, cq, us: np.ndarray, k_prev: np.ndarray,
              u_min: np.ndarray, u_max: np.ndarray, mu: float):
    """One box-DDP backward pass; ``None`` if some ``Quu`` is not positive definite.

    Infinite ``u_min``, ``u_max`` give the unconstrained pass (``limits='clamp'``).
    """
    H, nx, nu = B.shape
    K = np.zeros((H, nu, nx))
    k = np.zeros((H, nu))
    Vx = cq.lx_T.copy()
    Vxx = cq.lxx_T.copy()
    dV = np.zeros(2)
    reg = mu * np.eye(nx)
    for t in range(H - 1, -1, -1):
        At, Bt = A[t], B[t]
        Qx = cq.lx[t] + At.T @ Vx
        Qu = cq.lu[t] + Bt.T @ Vx
        VB = Vxx @ Bt
        Qxx = cq.lxx[t] + At.T @ Vxx @ At
        Vreg = Vxx + reg
        VregB = Vreg @ Bt
        Quu = cq.luu[t] + Bt.T @ VregB
        Qux = cq.lux[t] + VregB.T @ At
        Quu = 0.5 * (Quu + Quu.T)
        kt, status, free, factor = box_qp(Quu, Qu, u_min - us[t], u_max - us[t], k_prev[t])
        if status < 0:
            return None
        Kt = np.zeros((nu, nx))
        if factor is not None and free.any():
            Kt[free] = -cho_solve(factor, Qux[free])
        Quu_plain = cq.luu[t] + Bt.T @ VB
        Qux_plain = cq.lux[t] + VB.T @ At
        dV += np.array([kt @ Qu, 0.5 * kt @ Quu_plain @ kt])
        Vx = Qx + Kt.T @ Quu_plain @ kt + Kt.T @ Qu + Qux_plain.T @ kt
        Vxx = Qxx + Kt.T @ Quu_plain @ Kt + Kt.T @ Qux_plain + Qux_plain.T @ Kt
        Vxx = 0.5 * (Vxx + Vxx.T)
        K[t], k[t] = Kt, kt
    return K, k, dV


def _forward(task: Task, xs: np.ndarray, us: np.ndarray, K: np.ndarray, k: np.ndarray,
             alphas: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rollouts of ``u = clip(u + alpha k + K (x_new - x))`` for every ``alpha`` at once."""
    n_a = alphas.shape[0]
    H = us.shape[0]
    X = np.empty((n_a, H + 1, task.nx))
    U = np.empty((n_a, H, task.nu))
    X[:, 0] = xs[0]
    for t in range(H):
        u = us[t] + alphas[:, None] * k[t] + (X[:, t] - xs[t]) @ K[t].T
        U[:, t] = task.clip(u)
        X[:, t + 1] = task.dynamics(X[:, t], U[:, t])
    return X, U, task.cost(X, U)


def ilqr(task: Task, us0: np.ndarray | None = None, max_iter: int = 5000, tol: float = 1e-7,
         mu_init: float = 1.0, mu_min: float = 1e-6, mu_max: float = 1e10,
         mu_factor: float = 1.6, z_min: float = 0.0, grad_tol: float = 1e-7,
         patience: int = 3, alphas: np.ndarray = ALPHAS, limits: str = 'box') -> BaselineResult:
    """Optimise ``J`` by box-DDP iLQR and return the feedback policy about its optimum.

    ``limits``: ``'box'`` (box-QP in the backward pass, the default) or ``'clamp'`` (the
    backward pass unconstrained, only the forward pass clamps; module docstring).

    ``us0`` initial inputs (default: the task's ``input_prior_mean``, clipped). The
    regularisation ``mu`` starts at ``mu_init`` and follows the schedule of Tassa et al.
    2012 (factor ``mu_factor``, reset to 0 below ``mu_min``, give up above ``mu_max``).
    Stops (``converged``) when the relative improvement of ``patience`` consecutive
    accepted steps is below ``tol``, when the model's expected reduction of a rejected
    step is below ``tol``, or when the feed-forward step is below ``grad_tol`` (relative to
    ``|u| + 1``). ``patience > 1`` matters: from a symmetric start such as the hanging
    cartpole the Gauss-Newton model misses the negative curvature of ``cos(theta)`` at
    ``theta = pi`` and the first improvements are tiny but growing geometrically.
    ``max_iter`` is a cap the protocol's runs do not reach: on input-prior draws 0..9
    the stopping test fires after 25-60 iterations on the cartpole and 31-2561 on the
    pendulum (draws 1, 2, 5, 6, 7 need 2002-2561 full Gauss-Newton steps, ``alpha = 1``,
    ``mu = 0``, each improving ``J`` by a little more than ``tol``, draw 4 needs 232;
    docs/results/gps.md, first section).

    The returned policy is ``u = u* + K (x - x*)`` with the box-DDP gains of a final
    backward pass about the optimum (clamped directions carry no feedback). ``info``
    holds the regularisation and step-size histories.
    """
    if limits not in LIMITS:
        raise ValueError(f"limits must be one of {', '.join(LIMITS)}, got {limits!r}")
    lower, upper = (task.u_min, task.u_max) if limits == 'box' else \
        (np.full(task.nu, -np.inf), np.full(task.nu, np.inf))
    start = time.perf_counter()
    us = task.clip(np.array(task.input_prior_mean if us0 is None else us0, dtype=float))
    xs = rollout(task, us)
    cost = float(task.cost(xs, us))
    history = [cost]
    mu, dmu = float(mu_init), 1.0
    k_prev = np.zeros_like(us)
    converged = False
    mus: list[float] = []
    steps: list[float] = []
    iterations = 0
    small = 0
    A, B = dynamics_jacobians(task, xs, us)
    cq = quadratize_cost(task, xs, us)
    recompute = False
    for _ in range(max_iter):
        iterations += 1
        if recompute:
            A, B = dynamics_jacobians(task, xs, us)
            cq = quadratize_cost(task, xs, us)
            recompute = False
        out = None
        while out is None:
            out = _backward(A, B, cq, us, k_prev, lower, upper, mu)
            if out is None:
                dmu = max(dmu * mu_factor, mu_factor)
                mu = max(mu * dmu, mu_min)
                if mu > mu_max:
                    break
        if out is None:
            break
        K, k, dV = out
        mus.append(mu)
        if np.max(np.abs(k) / (np.abs(us) + 1.0)) < grad_tol and mu < 1e-5:
            converged = True
            history.append(cost)
            break
        X, U, costs = _forward(task, xs, us, K, k, alphas)
        expected = -(alphas * dV[0] + alphas ** 2 * dV[1])
        actual = cost - costs
        ratio = np.where(expected > 0, actual / np.where(expected > 0, expected, 1.0),
                         np.sign(actual))
        ok = np.flatnonzero((ratio > z_min) & np.isfinite(costs))
        if ok.size:
            j = int(ok[0])
            improvement = cost - float(costs[j])
            xs, us, cost = X[j], U[j], float(costs[j])
            k_prev = k
            history.append(cost)
            steps.append(float(alphas[j]))
            recompute = True
            dmu = min(dmu / mu_factor, 1.0 / mu_factor)
            mu = mu * dmu if mu * dmu > mu_min else 0.0
            small = small + 1 if improvement < tol * abs(cost) else 0
            if small >= patience:
                converged = True
                break
        else:
            history.append(cost)
            steps.append(0.0)
            if expected[0] <= tol * abs(cost):
                converged = True
                break
            dmu = max(dmu * mu_factor, mu_factor)
            mu = max(mu * dmu, mu_min)
            if mu > mu_max:
                break
    A, B = dynamics_jacobians(task, xs, us)
    cq = quadratize_cost(task, xs, us)
    final = None
    mu_final = 0.0
    while final is None and mu_final <= mu_max:
        final = _backward(A, B, cq, us, np.zeros_like(us), lower, upper, mu_final)
        mu_final = max(mu_final * 10.0, mu_min)
    K = final[0] if final is not None else np.zeros((task.horizon, task.nu, task.nx))
    policy = feedback_policy(task, xs, us, K)
    return BaselineResult(
        name='ilqr' if limits == 'box' else 'ilqr_clamp', policy=policy, xs=xs, us=us,
        cost=cost, cost_history=history,
        iterations=iterations, converged=converged, wall_time=time.perf_counter() - start,
        info={'limits': limits, 'mu': mus, 'alpha': steps, 'gains': K, 'feedforward': final[1]
              if final is not None else None})
