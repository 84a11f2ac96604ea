"""GPS trajectory optimisation: KL-constrained linear-Gaussian control, the (S, FB) baseline.

Method section 8; the trajectory-optimisation step of guided policy search (Levine &
Koltun 2013, "Guided policy search", ICML, and "Variational policy search via trajectory
optimization", NIPS), in the KL-bounded form written out by Levine & Abbeel 2014
("Learning neural network policies with guided policy search under unknown dynamics",
NIPS, section 3.1). With a linear-Gaussian controller ``p(u|x) = N(K x + k, C)`` and the
previous trajectory distribution ``p^(tau)``, each iteration solves::

    min_p E_p[J(tau)] - nu H(p)   s.t.   KL(p(tau) || p^(tau)) <= epsilon

``nu`` (``entropy``) is the maximum-entropy weight of Levine & Koltun 2013 (their
trajectory distribution is ``p(tau) ~ exp(-J(tau))``, ``nu = 1``); ``nu = 0`` is the
plain KL-bounded problem of Levine & Abbeel. The Lagrangian is the maximum-entropy LQG
problem with cost ``J - eta log p^(u|x)`` and temperature ``eta + nu`` (Levine & Abbeel
2014, eq. 3): the Q-function's quadratic part is the usual Riccati one on the modified
cost, the new controller is ``K = -Quu^-1 Qux``, ``k = -Quu^-1 qu``,
``C = (eta + nu) Quu^-1``. The dual variable ``eta`` is found by bracketing and
log-space bisection until ``KL ~= epsilon`` (within ``kl_tol``, always on the feasible
side, ``KL <= epsilon (1 + kl_tol)``; with ``nu > 0`` the bound can be inactive, then
``eta -> eta_min``). Without the entropy term the covariance collapses by as much as the
KL budget allows and the mean then moves by only ``~ sqrt(epsilon C)`` per step, which
makes the plain form very slow on the swing-ups.

Stochastic (S) setting (method section 4): the trajectory distribution is propagated
with the task's process noise ``Sigma_eta``. Each iteration linearises the dynamics about
the *current trajectory distribution*: statistical linearisation by spherical cubature
of the joint ``N(mu_s, S_s)`` of ``s = [x; u]`` (``linearization='cubature'``, default:
``F = C_sx' S_s^-1``, ``c = m_+ - F mu_s``, with the linearisation residual
``P - F S_s F'`` added to ``Sigma_eta`` as dynamics noise, the analogue of Levine &
Abbeel's fitted dynamics covariance; it also sees the input clipping of the plant) or
first-order Taylor at the mean (``'taylor'``). The cost is quadratised Gauss-Newton at the
marginal means (:mod:`derivatives`). ``KL(p || p^)`` is evaluated exactly on that local
linear-Gaussian model (the same dynamics for both, so it is the sum over ``t`` of the
expected KL of the conditionals, ``E_{p(x_t)} KL(p(u|x_t) || p^(u|x_t))``); the expected
cost is the cubature estimate of ``E[J]`` under the marginals re-propagated through the
nonlinear dynamics.

Initial distribution: ``K = 0``, ``k = input_prior_mean``, ``C = input_prior_cov`` (the
input prior i2c starts from). The executed policy is the controller's mean ``k + K x``;
its ``Sigma`` is ``C``.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from i2c_ros.baselines.derivatives import dynamics_jacobians, quadratize_cost
from i2c_ros.baselines.lqr import BaselineResult, deterministic_cost
from i2c_ros.policy import Policy
from i2c_ros.tasks.task import Task

JITTER = 1e-12


@dataclass(frozen=True)
class Controller:
    """Linear-Gaussian controller ``p(u_t | x_t) = N(K_t x_t + k_t, C_t)`` over the horizon."""

    K: np.ndarray
    k: np.ndarray
    C: np.ndarray


@dataclass(frozen=True)
class Distribution:
    """Marginals of a trajectory distribution and its local linear-Gaussian dynamics.

    ``mu_x (H+1, nx)``, ``S_x (H+1, nx, nx)``, ``mu_u (H, nu)``, ``S_u (H, nu, nu)``;
    dynamics ``x_{t+1} = F_t [x_t; u_t] + c_t + w_t``, ``w_t ~ N(0, N_t)`` with
    ``F (H, nx, nx+nu)``, ``c (H, nx)``, ``N (H, nx, nx)``; ``expected_cost`` ``E[J]``.
    """

    mu_x: np.ndarray
    S_x: np.ndarray
    mu_u: np.ndarray
    S_u: np.ndarray
    F: np.ndarray
    c: np.ndarray
    N: np.ndarray
    expected_cost: float


def _sym(S: np.ndarray) -> np.ndarray:
    return 0.5 * (S + np.swapaxes(S, -1, -2))


def _cubature(mean: np.ndarray, cov: np.ndarray) -> np.ndarray:
    """The ``2n`` spherical-cubature points ``mean +- sqrt(n) L e_i`` (method section 3)."""
    n = mean.shape[0]
    L = np.linalg.cholesky(_sym(cov) + JITTER * np.eye(n))
    d = np.sqrt(n) * L.T
    return np.concatenate([mean + d, mean - d], axis=0)


def propagate(task: Task, ctrl: Controller, linearization: str = 'cubature',
              process_noise: np.ndarray | None = None) -> Distribution:
    """Assumed-density forward pass of ``ctrl`` on the stochastic task, with linearisation.

    From ``N(x0, x0_cov)``: joint ``N(mu_s, S_s)`` under the controller, moments of the
    dynamics (cubature or Taylor), ``S_{x,t+1} = P + Sigma_eta``. Returns the marginals, the
    local linear-Gaussian model about them and the cubature estimate of ``E[J]``.
    """
    H, nx, nu = task.horizon, task.nx, task.nu
    n = nx + nu
    noise = task.process_noise if process_noise is None else process_noise
    mu_x = np.empty((H + 1, nx))
    S_x = np.empty((H + 1, nx, nx))
    mu_u = np.empty((H, nu))
    S_u = np.empty((H, nu, nu))
    F = np.empty((H, nx, n))
    c = np.empty((H, nx))
    N = np.empty((H, nx, nx))
    mu_x[0], S_x[0] = task.x0, task.x0_cov
    pts_all = np.empty((H, 2 * n, n))
    for t in range(H):
        Kt = ctrl.K[t]
        mu_u[t] = Kt @ mu_x[t] + ctrl.k[t]
        Sxu = S_x[t] @ Kt.T
        S_u[t] = _sym(Kt @ Sxu + ctrl.C[t])
        mu_s = np.concatenate([mu_x[t], mu_u[t]])
        S_s = np.block([[S_x[t], Sxu], [Sxu.T, S_u[t]]])
        pts = _cubature(mu_s, S_s)
        pts_all[t] = pts
        if linearization == 'cubature':
            y = task.dynamics(pts[:, :nx], pts[:, nx:])
            m = y.mean(axis=0)
            dy = y - m
            ds = pts - mu_s
            P = dy.T @ dy / (2 * n)
            C_sy = ds.T @ dy / (2 * n)
            Ft = np.linalg.solve(S_s + JITTER * np.eye(n), C_sy).T
            resid = _sym(P - Ft @ S_s @ Ft.T)
            w, v = np.linalg.eigh(resid)
            resid = (v * np.maximum(w, 0.0)) @ v.T
        else:
            A, B = dynamics_jacobians(task, mu_x[t][None], mu_u[t][None])
            Ft = np.concatenate([A[0], B[0]], axis=1)
            m = task.dynamics(mu_x[t][None], mu_u[t][None])[0]
            resid = np.zeros((nx, nx))
        F[t], c[t], N[t] = Ft, m - Ft @ mu_s, _sym(resid + noise)
        mu_x[t + 1] = m
        S_x[t + 1] = _sym(Ft @ S_s @ Ft.T + N[t])
    pts = pts_all.reshape(-1, n)
    e = task.features(pts[:, :nx], pts[:, nx:]) - task.z_target
    running = np.einsum('bi,ij,bj->', e, task.W, e) / (2 * n)
    ptsT = _cubature(mu_x[H], S_x[H])
    eT = task.phi_T(ptsT) - task.zT_target
    terminal = np.einsum('bi,ij,bj->', eT, task.Qf, eT) / (2 * nx)
    return Distribution(mu_x, S_x, mu_u, S_u, F, c, N, float(running + terminal))


def _backward(dist: Distribution, cq, prev: Controller, prev_Cinv: np.ndarray,
              eta: float, entropy: float) -> Controller | None:
    """Max-entropy LQG backward pass on cost ``J - eta log p^(u|x)`` (``None`` if not PD).

    Absolute coordinates on the affine model ``x' = F s + c``; the cost's Gauss-Newton
    quadratisation about the marginal means ``mu_s`` (Levine & Abbeel 2014, section 3.1).
    """
    H, nx, n = dist.F.shape
    nu = n - nx
    K = np.empty((H, nu, nx))
    k = np.empty((H, nu))
    C = np.empty((H, nu, nu))
    V = cq.lxx_T
    v = cq.lx_T - cq.lxx_T @ dist.mu_x[H]
    for t in range(H - 1, -1, -1):
        mu_s = np.concatenate([dist.mu_x[t], dist.mu_u[t]])
        Hs = np.block([[cq.lxx[t], cq.lux[t].T], [cq.lux[t], cq.luu[t]]])
        hs = np.concatenate([cq.lx[t], cq.lu[t]]) - Hs @ mu_s
        Ci, Kp, kp = prev_Cinv[t], prev.K[t], prev.k[t]
        CiK = Ci @ Kp
        Hs = Hs + eta * np.block([[Kp.T @ CiK, -CiK.T], [-CiK, Ci]])
        hs = hs + eta * np.concatenate([CiK.T @ kp, -Ci @ kp])
        Ft = dist.F[t]
        FV = Ft.T @ V
        Qss = Hs + FV @ Ft
        qs = hs + FV @ dist.c[t] + Ft.T @ v
        Quu = _sym(Qss[nx:, nx:])
        try:
            L = np.linalg.cholesky(Quu)
        except np.linalg.LinAlgError:
            return None
        Linv = np.linalg.inv(L)
        Quu_inv = Linv.T @ Linv
        Qux = Qss[nx:, :nx]
        K[t] = -Quu_inv @ Qux
        k[t] = -Quu_inv @ qs[nx:]
        C[t] = _sym((eta + entropy) * Quu_inv)
        V = _sym(Qss[:nx, :nx] + Qux.T @ K[t])
        v = qs[:nx] + Qux.T @ k[t]
    return Controller(K, k, C)


def expected_kl(new: Controller, prev: Controller, prev_Cinv: np.ndarray, mu_x: np.ndarray,
                S_x: np.ndarray) -> float:
    """``sum_t E_{N(mu_x,t, S_x,t)} KL(N(K x + k, C) || N(K^ x + k^, C^))`` in closed form."""
    nu = new.k.shape[1]
    H = new.k.shape[0]
    D = new.K - prev.K
    m = np.einsum('tij,tj->ti', D, mu_x[:H]) + new.k - prev.k
    quad = np.einsum('ti,tij,tj->t', m, prev_Cinv, m)
    spread = np.einsum('tai,tab,tbj,tji->t', D, prev_Cinv, D, S_x[:H])
    trace = np.einsum('tij,tji->t', prev_Cinv, new.C)
    logdet = np.linalg.slogdet(prev.C)[1] - np.linalg.slogdet(new.C)[1]
    return float(0.5 * np.sum(trace - nu + logdet + quad + spread))


def _linear_marginals(dist: Distribution, ctrl: Controller, x0: np.ndarray,
                      x0_cov: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """State marginals of ``ctrl`` on the local linear-Gaussian model of ``dist``."""
    H, nx, n = dist.F.shape
    mu = np.empty((H + 1, nx))
    S = np.empty((H + 1, nx, nx))
    mu[0], S[0] = x0, x0_cov
    for t in range(H):
        Ft = dist.F[t]
        Fx, Fu = Ft[:, :nx], Ft[:, nx:]
        Acl = Fx + Fu @ ctrl.K[t]
        mu[t + 1] = Acl @ mu[t] + Fu @ ctrl.k[t] + dist.c[t]
        S[t + 1] = _sym(Acl @ S[t] @ Acl.T + Fu @ ctrl.C[t] @ Fu.T + dist.N[t])
    return mu, S


def kl_step(task: Task, dist: Distribution, prev: Controller, epsilon: float, eta: float,
            kl_tol: float = 0.05, eta_min: float = 1e-10, eta_max: float = 1e16,
            max_evals: int = 80, entropy: float = 1.0) -> tuple[Controller, float, float, int]:
    """One KL-bounded LQG step: the new controller, its KL, the dual ``eta``, evaluations.

    ``KL(eta)`` decreases in ``eta`` (for ``entropy = 0`` it diverges as ``eta -> 0``,
    where ``C -> 0``). Starting from the previous ``eta``: geometric bracketing (factor
    10), then bisection of ``log eta`` until ``|KL - epsilon| <= kl_tol epsilon``. The
    returned controller is always feasible, ``KL <= epsilon (1 + kl_tol)``: the upper end
    of the bracket if the evaluation budget runs out, the ``eta_min`` solution if even
    that stays inside the bound. ``entropy`` is the maximum-entropy weight ``nu``.
    """
    cq = quadratize_cost(task, dist.mu_x, dist.mu_u)
    prev_Cinv = np.linalg.inv(prev.C)
    evals = 0

    def evaluate(e: float) -> tuple[Controller | None, float]:
        nonlocal evals
        evals += 1
        ctrl = _backward(dist, cq, prev, prev_Cinv, e, entropy)
        if ctrl is None:
            return None, np.inf
        mu, S = _linear_marginals(dist, ctrl, task.x0, task.x0_cov)
        kl = expected_kl(ctrl, prev, prev_Cinv, mu, S)
        return ctrl, kl if np.isfinite(kl) else np.inf

    def found(ctrl: Controller | None, kl: float, eta: float
              ) -> tuple[Controller, float, float, int]:
        if ctrl is None:  # only with KL = inf, which no bound accepts
            raise RuntimeError('GPS dual search: accepted an infeasible step')
        return ctrl, kl, eta, evals

    hi_bound = epsilon * (1.0 + kl_tol)
    lo_bound = epsilon * (1.0 - kl_tol)
    eta = float(np.clip(eta, eta_min, eta_max))
    ctrl, kl = evaluate(eta)
    if lo_bound <= kl <= hi_bound:
        return found(ctrl, kl, eta)
    best = None
    if kl > hi_bound:
        lo = eta
        while True:
            if eta >= eta_max or evals >= max_evals:
                raise RuntimeError('GPS dual search: no eta up to eta_max meets the KL bound')
            eta = min(eta * 10.0, eta_max)
            ctrl, kl = evaluate(eta)
            if kl <= hi_bound:
                hi, best = eta, (ctrl, kl, eta)
                break
            lo = eta
    else:
        hi, best = eta, (ctrl, kl, eta)
        while True:
            if eta <= eta_min or evals >= max_evals:
                return found(*best)
            eta = max(eta / 10.0, eta_min)
            ctrl, kl = evaluate(eta)
            if kl > hi_bound:
                lo = eta
                break
            hi, best = eta, (ctrl, kl, eta)
            if kl >= lo_bound:
                return found(ctrl, kl, eta)
    if best[1] >= lo_bound:
        return found(*best)
    while evals < max_evals and hi / lo > 1.0 + 1e-9:
        eta = float(np.sqrt(lo * hi))
        ctrl, kl = evaluate(eta)
        if kl > hi_bound:
            lo = eta
        else:
            hi, best = eta, (ctrl, kl, eta)
            if kl >= lo_bound:
                break
    return found(*best)


@dataclass
class GPSResult(BaselineResult):
    """:class:`BaselineResult` plus the GPS diagnostics, one entry per iteration.

    ``kl``: achieved ``KL(p_i || p_{i-1})`` on the local model (the bounded quantity);
    ``kl_propagated``: the same KL under the re-propagated nonlinear marginals;
    ``eta``: the dual variable; ``expected_cost``: ``E[J]`` of the trajectory
    distribution (entry 0: the initial one; equal to ``cost_history``);
    ``deterministic_costs``: ``J`` of the mean policy's noiseless rollout;
    ``controller``: the final linear-Gaussian controller; ``distribution``: its marginals.
    """

    kl: list[float] | None = None
    kl_propagated: list[float] | None = None
    eta: list[float] | None = None
    expected_cost: list[float] | None = None
    deterministic_costs: list[float] | None = None
    controller: Controller | None = None
    distribution: Distribution | None = None


def _policy(task: Task, ctrl: Controller, dist: Distribution) -> Policy:
    """The executable policy: mean ``k + K x``, ``Sigma = C``, GPS's own marginals."""
    return Policy(K=ctrl.K.copy(), k=ctrl.k.copy(), Sigma=ctrl.C.copy(),
                  mx=dist.mu_x[:-1].copy(), Sx=dist.S_x[:-1].copy(), mu=dist.mu_u.copy(),
                  Su=dist.S_u.copy(), u_min=np.array(task.u_min, dtype=float),
                  u_max=np.array(task.u_max, dtype=float), expert=False)


def gps(task: Task, epsilon: float = 10.0, max_iter: int = 100, tol: float = 1e-4,
        patience: int = 3, linearization: str = 'cubature', eta0: float = 1.0,
        kl_tol: float = 0.05, initial_cov: np.ndarray | None = None,
        entropy: float = 10.0) -> GPSResult:
    """Optimise the expected cost by KL-bounded linear-Gaussian steps (module docstring).

    ``epsilon``: KL step size per iteration (whole trajectory, nats); ``entropy``: the
    maximum-entropy weight ``nu`` (in units of ``J``). The default ``nu = 10`` is a
    measured choice: with ``nu = 1`` (Levine & Koltun's unscaled temperature) 100
    iterations end at ``J = 19.0e3`` on the pendulum and ``111.8e3`` on the cartpole
    (``epsilon = 50``); with ``nu = 10`` at ``17.3e3`` and ``76.6e3``; ``nu = 100`` makes
    the pendulum's expected cost erratic (inputs saturate under the wide controller).
    Stops after
    ``max_iter`` iterations or when the relative change of the expected cost stays below
    ``tol`` for ``patience`` iterations (``converged``). ``initial_cov`` overrides the
    initial controller covariance (default ``input_prior_cov``). The returned ``xs``,
    ``us``, ``cost`` are the noiseless closed-loop rollout of the mean policy;
    ``cost_history`` is the expected cost per iteration.
    """
    if linearization not in ('cubature', 'taylor'):
        raise ValueError(f"linearization must be 'cubature' or 'taylor', got {linearization!r}")
    if epsilon <= 0:
        raise ValueError(f'epsilon must be positive, got {epsilon}')
    start = time.perf_counter()
    H, nx, nu = task.horizon, task.nx, task.nu
    cov = task.input_prior_cov if initial_cov is None else np.asarray(initial_cov, float)
    ctrl = Controller(np.zeros((H, nu, nx)), np.array(task.input_prior_mean, dtype=float),
                      np.broadcast_to(np.atleast_2d(cov), (H, nu, nu)).copy())
    dist = propagate(task, ctrl, linearization)
    expected = [dist.expected_cost]
    det = [deterministic_cost(task, _policy(task, ctrl, dist))[0]]
    kls: list[float] = []
    kls_prop: list[float] = []
    etas: list[float] = []
    evals: list[int] = []
    eta = float(eta0)
    converged = False
    small = 0
    iterations = 0
    for _ in range(max_iter):
        iterations += 1
        new, kl, eta, n_eval = kl_step(task, dist, ctrl, epsilon, eta, kl_tol=kl_tol,
                                       entropy=entropy)
        new_dist = propagate(task, new, linearization)
        kls_prop.append(expected_kl(new, ctrl, np.linalg.inv(ctrl.C), new_dist.mu_x,
                                    new_dist.S_x))
        ctrl, dist = new, new_dist
        kls.append(kl)
        etas.append(eta)
        evals.append(n_eval)
        expected.append(dist.expected_cost)
        det.append(deterministic_cost(task, _policy(task, ctrl, dist))[0])
        change = abs(expected[-2] - expected[-1]) / max(abs(expected[-1]), 1e-12)
        small = small + 1 if change < tol else 0
        if small >= patience:
            converged = True
            break
    policy = _policy(task, ctrl, dist)
    cost, xs, us = deterministic_cost(task, policy)
    return GPSResult(
        name='gps', policy=policy, xs=xs, us=us, cost=cost, cost_history=list(expected),
        iterations=iterations, converged=converged, wall_time=time.perf_counter() - start,
        info={'dual_evaluations': evals, 'epsilon': epsilon, 'linearization': linearization},
        kl=kls, kl_propagated=kls_prop, eta=etas, expected_cost=list(expected),
        deterministic_costs=det, controller=ctrl, distribution=dist)
