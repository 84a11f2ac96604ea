"""Covariance control: the terminal posterior set by the target (method section 6).

The paper (section IV-C) fuses the target with the tempered forward prediction,
``p(x_H) ∝ N(x; mu*, Sigma*) N(x; m_+, S_+)^beta`` (:mod:`.terminal`, annealing
``beta = 1 / iteration``), and lets the EM iterations ("forward and backward Riccati
equations until both boundary conditions hold") do the rest. Taken literally - every
posterior joint becomes the next prior, the cost is applied again, the smoother uses the
plant noise - the *posterior* terminal marginal meets the target but the closed loop of
the policy read out of it does not: on the linear system of method section 7 the
closed-loop ``KL(N(m_H^cl, S_H^cl) || N(mu*, Sigma*))`` stalls at 0.064 / 7.3 / 195 for
``alpha`` = 1e-3 / 1e-2 / 0.1. :func:`solve` implements the iteration below instead;
``docs/results/covariance.md`` has the numbers.

Derivation. The problem: among policies ``pi_t(u | x)``, minimise the i2c objective
``sum_t E[alpha/2 u'Ru (+ state costs)] + E KL(pi_t(.|x_t) || p0)`` (``p0`` the input
prior) subject to the *closed-loop* terminal marginal ``x_H ~ N(mu*, Sigma*)``, closed
loop meaning the plant ``x' = f(x, u) + eta``. In the state-action occupancy measures
the objective is convex and the constraints are linear, so a Lagrange multiplier on
``x_H`` exists; for a linear-Gaussian system it is quadratic,
``l(x) = 1/2 x'Lam x - eta'x`` (the paper: ``Sigma_xi_T`` "acts as the Lagrange
multiplier"). For fixed ``l`` the optimal policy is the soft (maximum-entropy) optimal
controller with terminal cost ``l``: ``pi_t ∝ p0(u) exp(-c(u) - E_eta V_{t+1}(f(x,u) +
eta))``, and for quadratic ``V`` the noise only adds a constant, so ``pi`` is the
conditional of the **certainty-equivalent** smoother. (The smoother of the S setting
instead conditions the noise on the future, ``V <- -log E exp(-V)``, the risk-seeking
recursion ``P <- (P^-1 + Sigma_eta)^-1`` of section IV-B: its posterior state
marginals are reachable by no policy.)

Let iteration ``i + 1`` use the closed-loop (FB) prior built from the previous
posterior's conditional ``pi_i`` and **not** apply the cost again (``pi_i`` contains it).
For deterministic dynamics the prior process telescopes, ``Q_i(tau) ∝ p(x_0) e^{V_0(x_0)}
prod_t p0(u_t) e^{-c(u_t)} delta(x_{t+1} - f) e^{-l_i(x_H)}``, so a CE smoother given a
terminal posterior ``p_H`` returns the conditionals of ``Q_i(tau) g(x_H)``,
``g = p_H / N(m_+, S_+)``: the policy ``pi(l_i - log g)``. The multiplier accumulates in
the prior, ``l_{i+1} = l_i - log g_i``. We choose

    g_i = N(mu*, Sigma*) N(m_ref, S_ref)^(beta - 1),
    i.e.  S_H^-1 = S_+^-1 + Sigma*^-1 + (beta - 1) S_ref^-1  (same for S^-1 m),

with ``N(m_ref, S_ref)`` the **closed-loop prediction** of ``pi_i``: the forward pass of
the same prior with the planner's process noise (S setting: the plant's). With
``beta = 0`` the increment vanishes exactly when the closed loop meets the target, so
the fixed point satisfies the constraint, and its policy is ``pi(l*)``, the constrained
optimum. Without noise (CE) ``m_ref, S_ref = m_+, S_+`` and the rule is the paper's
fusion. ``beta = 1 / iteration`` (:func:`beta_schedule`) moves the fixed point of
iteration ``i`` to a closed loop ``Sigma* (1 - beta)``; ``beta = 0`` (``'exact'``) is the
hard constraint from the start.

The old iteration fails on both counts: re-applying ``alpha R`` every iteration gives
the inputs a precision ``i alpha R`` after ``i`` iterations (no fixed point), and the
noise-conditioned smoother fused with the filtered prediction targets the posterior, not
the closed loop. Its converged policy equals an independent root-find of the multiplier
(dual); the S-setting smoother without the cost re-applied also meets the constraint but
at a higher input cost (docs/results/covariance.md has both measured).

Every iteration after the first uses the FB prior whatever ``mode`` the solver has (the
multiplier lives in the conditional) and keeps ``alpha`` fixed (it is the temperature of
the objective, not a free parameter); passes run on the plain numpy path.
"""
from __future__ import annotations

import time
from typing import Protocol

import numpy as np

from i2c_ros.solver.conditionals import conditionals
from i2c_ros.solver.constants import FB, FF, SolverError
from i2c_ros.solver.options import SolverOptions
from i2c_ros.solver.passes import Pass
from i2c_ros.solver.solution import Solution
from i2c_ros.tasks import Task

Gaussian = tuple[np.ndarray, np.ndarray]


class Solver(Protocol):
    """What covariance control needs of the solver (:class:`~i2c_ros.solver.i2c.I2C`)."""

    task: Task
    options: SolverOptions
    alpha0: float

    @property
    def model_noise(self) -> np.ndarray:
        """The planner model's process noise."""

    def cold_prior(self) -> tuple[np.ndarray, np.ndarray]:
        """The iteration-one prior joint."""

    def shifted_prior(self, sol: Solution, shift: int) -> tuple[np.ndarray, np.ndarray]:
        """The warm-start prior joint."""

    def run_pass(self, x0: np.ndarray, S0: np.ndarray, pm: np.ndarray, pS: np.ndarray,
                 alpha: float, beta: float, out: Pass, mode: int | None = None,
                 noise: np.ndarray | None = None, target: Gaussian | None = None) -> None:
        """One E-step into ``out``; raises ``SolverError``."""

    def expected_cost(self, out: Pass) -> tuple[float, float]:
        """Expected running and terminal cost of a pass."""

    def solution(self, out: Pass, x0: np.ndarray, S0: np.ndarray, alpha: float,
                 alphas: np.ndarray, costs: np.ndarray, total_iterations: int,
                 seconds: float, iterations: int) -> Solution:
        """The solution of a finished pass."""


def beta_schedule(iteration: int) -> float:
    """Annealing temperature of iteration ``iteration >= 1``: ``1 / iteration`` (section 6)."""
    return 1.0 / max(int(iteration), 1)


def schedule_beta(schedule: str, iteration: int) -> float:
    """``beta`` of an iteration: :func:`beta_schedule` (``'anneal'``) or 0 (``'exact'``)."""
    return 0.0 if schedule == 'exact' else beta_schedule(iteration)


def _natural(m: np.ndarray, S: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    L = np.linalg.inv(0.5 * (S + S.T))
    return L @ m, 0.5 * (L + L.T)


def terminal_posterior(pred: Gaussian, reference: Gaussian, target: Gaussian,
                       beta: float) -> Gaussian:
    """``p(x_H) ∝ N(m_+, S_+) N(mu*, Sigma*) N(m_ref, S_ref)^(beta - 1)`` (module docstring).

    ``pred`` is the smoother's own (CE) terminal prediction, ``reference`` the closed-loop
    prediction with the planner's noise, ``target`` ``(mu*, Sigma*)``. With
    ``reference = pred`` this is :func:`~i2c_ros.solver.terminal.fuse_target`. Raises
    :class:`~i2c_ros.solver.constants.SolverError` if the result is not positive definite.
    """
    hp, Lp = _natural(*pred)
    hr, Lr = _natural(*reference)
    ht, Lt = _natural(*target)
    L = Lp + Lt + (beta - 1.0) * Lr
    h = hp + ht + (beta - 1.0) * hr
    lam = np.linalg.eigvalsh(0.5 * (L + L.T))
    if lam.min() <= 0.0:
        raise SolverError('covariance-control terminal posterior is not positive definite '
                          '(the closed-loop prediction is narrower than the smoother\'s)')
    S = np.linalg.inv(0.5 * (L + L.T))
    S = 0.5 * (S + S.T)
    return S @ h, S


def _pass(solver: Solver, x0: np.ndarray, S0: np.ndarray, pm: np.ndarray, pS: np.ndarray,
          mode: int, alpha: float, noise: np.ndarray, target: Gaussian, beta: float,
          out: Pass) -> None:
    """One E-step (plain path) with the given prior mode, cost scale, noise and terminal."""
    try:
        solver.run_pass(x0, S0, pm, pS, alpha, beta, out, mode=mode, noise=noise,
                        target=target)
    except SolverError as error:
        raise SolverError(f'covariance-control {error}') from None


def solve(solver: Solver, iterations: int, x0: np.ndarray, S0: np.ndarray,
          warm_start: Solution | None = None, shift: int = 0) -> Solution:
    """Covariance-control EM iterations (module docstring); called by :meth:`I2C.solve`.

    Cold start: iteration 1 is the usual open-loop E-step from the input prior with the
    cost applied once; warm start: every iteration uses the FB prior of ``warm_start``
    (shifted by ``shift``) and no cost update. ``extras`` of the solution hold, per
    iteration, ``reference_history`` (closed-loop prediction ``(m, S)`` of the policy the
    iteration started from), ``beta_history`` and ``controller_history``
    (``K, k, Sigma`` of the policy it produced).
    """
    task = solver.task
    goal = task.covariance_target
    if goal is None:
        raise ValueError(f'task {task.name!r} has no covariance target')
    target = (np.asarray(goal.mean, float), np.asarray(goal.cov, float))
    schedule = solver.options.covariance_control
    if warm_start is None:
        pm, pS = solver.cold_prior()
        offset = 0
    else:
        pm, pS = solver.shifted_prior(warm_start, shift)
        offset = warm_start.iterations
    alpha = solver.alpha0
    noise = np.asarray(solver.model_noise, float)
    noisy = bool(np.any(noise != 0.0))
    zero = np.zeros_like(noise)
    out = Pass.empty(task.horizon, task.nx, task.nu)
    ref = Pass.empty(task.horizon, task.nx, task.nu)
    refs: list[Gaussian] = []
    betas: list[float] = []
    controllers: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    costs: list[float] = []
    start = time.perf_counter()
    for it in range(1, int(iterations) + 1):
        first = warm_start is None and it == 1
        mode = FF if first else FB
        scale = alpha if first else 0.0
        beta = schedule_beta(schedule, it + offset)
        _pass(solver, x0, S0, pm, pS, mode, scale, zero, target, 1.0, out)
        pred = (out.mpred[-1].copy(), out.Spred[-1].copy())
        reference = pred
        if noisy:
            _pass(solver, x0, S0, pm, pS, mode, scale, noise, target, 1.0, ref)
            reference = (ref.mpred[-1].copy(), ref.Spred[-1].copy())
        terminal = terminal_posterior(pred, reference, target, beta)
        _pass(solver, x0, S0, pm, pS, mode, scale, zero, terminal, 0.0, out)
        pm, pS = out.ms.copy(), out.Ss.copy()
        K, k, Sigma, _ = conditionals(pm, pS, task.nx)
        refs.append(reference)
        betas.append(beta)
        controllers.append((K, k, Sigma))
        costs.append(solver.expected_cost(out)[0])
    seconds = time.perf_counter() - start
    alphas = np.full(int(iterations) + 1, alpha)
    sol = solver.solution(out, x0, S0, alpha, alphas, np.array(costs),
                          int(iterations) + offset, seconds, int(iterations))
    sol.extras.update({'reference_history': refs, 'beta_history': np.array(betas),
                       'controller_history': controllers, 'schedule': schedule})
    return sol
