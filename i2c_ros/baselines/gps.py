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

Step size (:mod:`gps_step`): ``epsilon`` of iteration ``i`` is ``0.2 H m_i`` with the
multiplier ``m_i`` adapted from the ratio of predicted to actual improvement (Levine &
Abbeel 2014 and the GPS code base, with the code's constants); ``step_rule='fixed'``
keeps one ``epsilon``. Stopping test: the relative change of ``E[J]`` below ``tol`` for
``patience`` iterations. The passes over the horizon are compiled
(:mod:`gps_kernels`).

Initial distribution: ``K = 0``, ``k = input_prior_mean``, ``C = input_prior_cov`` (the
input prior i2c starts from). The executed policy is the controller's mean ``k + K x``;
its ``Sigma`` is ``C``.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from i2c_ros.baselines import gps_kernels as kernels
from i2c_ros.baselines import gps_step
from i2c_ros.baselines.derivatives import CostQuadratic, dynamics_jacobians, quadratize_cost
from i2c_ros.baselines.gps_step import CHANGE_BOUNDS, KL_STEP, STEP_MULT_BOUNDS
from i2c_ros.baselines.lqr import BaselineResult, deterministic_cost
from i2c_ros.solver.policy import Policy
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
    local linear-Gaussian model about them and the cubature estimate of ``E[J]``. With a
    compiled model the cubature pass runs compiled
    (:func:`~i2c_ros.baselines.gps_kernels.propagate_cubature`), otherwise in numpy.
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
    pts_all = np.empty((H, 2 * n, n))
    out = (mu_x, S_x, mu_u, S_u, F, c, N, pts_all)
    model = task.compiled
    if linearization == 'cubature' and model is not None:
        if not kernels.propagate_cubature(
                model.dynamics, model.params, _c(ctrl.K), _c(ctrl.k), _c(ctrl.C), _c(task.x0),
                _c(task.x0_cov), _c(noise), *out):
            raise np.linalg.LinAlgError('GPS propagation: joint covariance not PD')
    else:
        _propagate_numpy(task, ctrl, linearization, np.asarray(noise, dtype=float), *out)
    pts = pts_all.reshape(-1, n)
    e = task.features(pts[:, :nx], pts[:, nx:]) - task.z_target
    running = np.einsum('bi,ij,bj->', e, task.W, e) / (2 * n)
    ptsT = _cubature(mu_x[H], S_x[H])
    eT = task.phi_T(ptsT) - task.zT_target
    terminal = np.einsum('bi,ij,bj->', eT, task.Qf, eT) / (2 * nx)
    return Distribution(mu_x, S_x, mu_u, S_u, F, c, N, float(running + terminal))


def _propagate_numpy(task: Task, ctrl: Controller, linearization: str, noise: np.ndarray,
                     mu_x: np.ndarray, S_x: np.ndarray, mu_u: np.ndarray, S_u: np.ndarray,
                     F: np.ndarray, c: np.ndarray, N: np.ndarray, pts_all: np.ndarray) -> None:
    """The per-step loop of :func:`propagate` in numpy (Taylor, or no compiled model)."""
    nx, n = task.nx, task.nx + task.nu
    mu_x[0], S_x[0] = task.x0, task.x0_cov
    for t in range(task.horizon):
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


def expected_kl(new: Controller, prev: Controller, prev_Cinv: np.ndarray, mu_x: np.ndarray,
                S_x: np.ndarray) -> float:
    """``sum_t E_{N(mu_x,t, S_x,t)} KL(N(K x + k, C) || N(K^ x + k^, C^))`` in closed form."""
    return float(kernels.expected_kl(
        _c(new.K), _c(new.k), _c(new.C), np.linalg.slogdet(new.C)[1], _c(prev.K),
        _c(prev.k), _c(prev_Cinv), np.linalg.slogdet(prev.C)[1], _c(mu_x), _c(S_x)))


def _c(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=float)


@dataclass(frozen=True)
class DualStep:
    """Outcome of :func:`kl_step`: the new controller and how the dual search found it.

    ``kl`` its expected KL to the previous controller on the local model, ``eta`` the dual
    variable, ``evaluations`` the number of dual evaluations; ``mu_x``, ``S_x`` its state
    marginals on the local linear-Gaussian model and ``cost`` the cost quadratisation
    used (the model's prediction, :func:`predicted_improvement`).
    """

    controller: Controller
    kl: float
    eta: float
    evaluations: int
    mu_x: np.ndarray
    S_x: np.ndarray
    cost: CostQuadratic


def kl_step(task: Task, dist: Distribution, prev: Controller, epsilon: float, eta: float,
            kl_tol: float = 0.05, eta_min: float = 1e-10, eta_max: float = 1e16,
            max_evals: int = 80, entropy: float = 1.0) -> DualStep:
    """One KL-bounded LQG step: the new controller, its KL, the dual ``eta``, evaluations.

    ``KL(eta)`` decreases in ``eta`` (for ``entropy = 0`` it diverges as ``eta -> 0``,
    where ``C -> 0``). Starting from the previous ``eta``: geometric bracketing (factor
    10), then bisection of ``log eta`` until ``|KL - epsilon| <= kl_tol epsilon``. The
    returned controller is always feasible, ``KL <= epsilon (1 + kl_tol)``: the upper end
    of the bracket if the evaluation budget runs out, the ``eta_min`` solution if even
    that stays inside the bound. ``entropy`` is the maximum-entropy weight ``nu``. Each
    evaluation is one call of the compiled :func:`~i2c_ros.baselines.gps_kernels.dual_evaluation`.
    """
    cq = quadratize_cost(task, dist.mu_x, dist.mu_u)
    prev_Cinv = np.linalg.inv(prev.C)
    H, nu, nx = prev.K.shape
    fixed = (_c(dist.F), _c(dist.c), _c(dist.N), _c(dist.mu_x), _c(dist.mu_u), _c(cq.lx),
             _c(cq.lu), _c(cq.lxx), _c(cq.luu), _c(cq.lux), _c(cq.lx_T), _c(cq.lxx_T),
             _c(prev.K), _c(prev.k), _c(prev_Cinv), np.linalg.slogdet(prev.C)[1],
             _c(task.x0), _c(task.x0_cov))
    evals = 0
    Candidate = tuple[Controller, np.ndarray, np.ndarray]

    def evaluate(e: float) -> tuple[Candidate | None, float]:
        nonlocal evals
        evals += 1
        K, k, C = np.empty((H, nu, nx)), np.empty((H, nu)), np.empty((H, nu, nu))
        mu, S = np.empty((H + 1, nx)), np.empty((H + 1, nx, nx))
        kl = float(kernels.dual_evaluation(*fixed, float(e), float(entropy), K, k, C, mu, S))
        if not np.isfinite(kl):
            return None, np.inf
        return (Controller(K, k, C), mu, S), kl

    def found(ctrl: Candidate | None, kl: float, eta: float) -> DualStep:
        if ctrl is None:  # only with KL = inf, which no bound accepts
            raise RuntimeError('GPS dual search: accepted an infeasible step')
        return DualStep(ctrl[0], kl, eta, evals, ctrl[1], ctrl[2], cq)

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
    ``epsilon``: the KL bound of each iteration; ``predicted_improvement``,
    ``actual_improvement``: the objective's decrease per iteration on the local model and
    after re-propagation (:mod:`gps_step`, also recorded with a fixed step);
    ``controller``: the final linear-Gaussian controller; ``distribution``: its marginals.
    """

    kl: list[float] | None = None
    epsilon: list[float] | None = None
    predicted_improvement: list[float] | None = None
    actual_improvement: list[float] | None = None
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


def noiseless_rollout(task: Task, ctrl: Controller, dist: Distribution
                      ) -> tuple[float, np.ndarray, np.ndarray]:
    """``J``, states and inputs of the mean policy ``clip(k + K x)`` without plant noise.

    Compiled (:func:`~i2c_ros.baselines.gps_kernels.closed_loop_rollout`) with a compiled
    model, else :func:`~i2c_ros.baselines.lqr.deterministic_cost`; the same rollout.
    """
    model = task.compiled
    if model is None:
        return deterministic_cost(task, _policy(task, ctrl, dist))
    xs = np.empty((task.horizon + 1, task.nx))
    us = np.empty((task.horizon, task.nu))
    kernels.closed_loop_rollout(model.dynamics, model.params, _c(ctrl.K), _c(ctrl.k),
                                _c(task.u_min), _c(task.u_max), _c(task.x0), xs, us)
    return float(task.cost(xs, us)), xs, us


def improvements(dist: Distribution, new_dist: Distribution, prev: Controller,
                 step: DualStep, entropy: float) -> tuple[float, float]:
    """Predicted and actual decrease of ``E[J] - nu sum_t H(p(u_t|x_t))`` by one step.

    Predicted: the Laplace estimates (:func:`~i2c_ros.baselines.gps_step.laplace_cost`)
    of the previous and the new controller on the local model the step was computed on;
    actual: the cubature ``E[J]`` before and after re-propagation (:mod:`gps_step`).
    """
    new = step.controller
    gain = entropy * (gps_step.entropy(new.C) - gps_step.entropy(prev.C))
    before = gps_step.laplace_cost(step.cost, dist.mu_x, dist.mu_u, prev.K, prev.k, prev.C,
                                   dist.mu_x, dist.S_x)
    after = gps_step.laplace_cost(step.cost, dist.mu_x, dist.mu_u, new.K, new.k, new.C,
                                  step.mu_x, step.S_x)
    return before - after + gain, dist.expected_cost - new_dist.expected_cost + gain


def gps(task: Task, epsilon: float | None = None, max_iter: int = 1000, tol: float = 1e-4,
        patience: int = 3, linearization: str = 'cubature', eta0: float = 1.0,
        kl_tol: float = 0.05, initial_cov: np.ndarray | None = None,
        entropy: float = 10.0, step_rule: str = 'adaptive',
        step_mult_bounds: tuple[float, float] = STEP_MULT_BOUNDS,
        change_bounds: tuple[float, float] = CHANGE_BOUNDS) -> GPSResult:
    """Optimise the expected cost by KL-bounded linear-Gaussian steps (module docstring).

    Step size: ``epsilon`` is the base KL bound per iteration (whole trajectory, nats),
    default ``KL_STEP * H = 0.2 H`` (the GPS code base's ``kl_step``). ``step_rule =
    'adaptive'`` (default) scales it every iteration by the multiplier of
    :func:`~i2c_ros.baselines.gps_step.step_multiplier`, the ratio rule of Levine & Abbeel
    2014 and their code (predicted against actual improvement, change per iteration in
    ``change_bounds`` = [0.1, 5], multiplier in ``step_mult_bounds`` = [0.01, 10], the
    code's values); ``'fixed'`` keeps ``epsilon`` for every iteration. ``entropy``: the
    maximum-entropy weight ``nu`` (in units of ``J``), default 10 (chosen against 1 and
    100 with the fixed step: docs/results/gps.md). Stopping test (``converged``): the
    relative change of the expected cost stays below ``tol`` for ``patience`` consecutive
    iterations; ``max_iter`` is a cap the protocol's runs do not reach
    (docs/results/gps.md). ``initial_cov``
    overrides the initial controller covariance (default ``input_prior_cov``). The
    returned ``xs``, ``us``, ``cost`` are the noiseless closed-loop rollout of the mean
    policy; ``cost_history`` is the expected cost per iteration.
    """
    if linearization not in ('cubature', 'taylor'):
        raise ValueError(f"linearization must be 'cubature' or 'taylor', got {linearization!r}")
    if step_rule not in ('adaptive', 'fixed'):
        raise ValueError(f"step_rule must be 'adaptive' or 'fixed', got {step_rule!r}")
    base = KL_STEP * task.horizon if epsilon is None else float(epsilon)
    if base <= 0:
        raise ValueError(f'epsilon must be positive, got {epsilon}')
    start = time.perf_counter()
    H, nx, nu = task.horizon, task.nx, task.nu
    cov = task.input_prior_cov if initial_cov is None else np.asarray(initial_cov, float)
    ctrl = Controller(np.zeros((H, nu, nx)), np.array(task.input_prior_mean, dtype=float),
                      np.broadcast_to(np.atleast_2d(cov), (H, nu, nu)).copy())
    dist = propagate(task, ctrl, linearization)
    expected = [dist.expected_cost]
    det = [noiseless_rollout(task, ctrl, dist)[0]]
    kls: list[float] = []
    kls_prop: list[float] = []
    etas: list[float] = []
    evals: list[int] = []
    epsilons: list[float] = []
    predicted: list[float] = []
    actual: list[float] = []
    eta = float(eta0)
    mult = 1.0
    converged = False
    small = 0
    iterations = 0
    for _ in range(max_iter):
        iterations += 1
        bound = base * mult if step_rule == 'adaptive' else base
        step = kl_step(task, dist, ctrl, bound, eta, kl_tol=kl_tol, entropy=entropy)
        new, eta = step.controller, step.eta
        new_dist = propagate(task, new, linearization)
        pred, act = improvements(dist, new_dist, ctrl, step, entropy)
        predicted.append(pred)
        actual.append(act)
        if step_rule == 'adaptive':
            mult = gps_step.step_multiplier(pred, act, mult, step_mult_bounds, change_bounds)
        kls_prop.append(expected_kl(new, ctrl, np.linalg.inv(ctrl.C), new_dist.mu_x,
                                    new_dist.S_x))
        ctrl, dist = new, new_dist
        kls.append(step.kl)
        etas.append(eta)
        evals.append(step.evaluations)
        epsilons.append(bound)
        expected.append(dist.expected_cost)
        det.append(noiseless_rollout(task, ctrl, dist)[0])
        change = abs(expected[-2] - expected[-1]) / max(abs(expected[-1]), 1e-12)
        small = small + 1 if change < tol else 0
        if small >= patience:
            converged = True
            break
    policy = _policy(task, ctrl, dist)
    cost, xs, us = noiseless_rollout(task, ctrl, dist)
    return GPSResult(
        name='gps', policy=policy, xs=xs, us=us, cost=cost, cost_history=list(expected),
        iterations=iterations, converged=converged, wall_time=time.perf_counter() - start,
        info={'dual_evaluations': evals, 'epsilon': base, 'step_rule': step_rule,
              'linearization': linearization},
        kl=kls, kl_propagated=kls_prop, eta=etas, expected_cost=list(expected),
        epsilon=epsilons, predicted_improvement=predicted, actual_improvement=actual,
        deterministic_costs=det, controller=ctrl, distribution=dist)
