"""The i2c EM loop: E-step, M-step for alpha, prior update and warm start.

Method sections 2 (E-step), 4 (settings and the expert controller), 5 (M-step and
the prior update between iterations) and 6 (covariance control). The public contract::

    sol = I2C(task, inference='cubature', mode='feedback', certainty_equivalent=True,
              alpha=1.0, alpha_adaptive=False, input_prior_mean=0.0,
              input_prior_cov=1e8).solve(iterations=1)
    sol.policy.K, sol.policy.k

or, with the options as one object, ``I2C(task, SolverOptions(mode='feedback'))``.
"""
from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np

from i2c_ros.inference.rules import rule_id
from i2c_ros.solver import constants, schedule
from i2c_ros.solver import covariance_control as cc
from i2c_ros.solver.active_set import active_factor
from i2c_ros.solver.box_prior import NUV_TOLERANCE, box_factor, box_weights
from i2c_ros.solver.clamp import TOLERANCE, clamp_policy
from i2c_ros.solver.conditionals import conditionals
from i2c_ros.solver.constants import (
    BOUNDS_ACTIVE,
    BOUNDS_CLIP,
    BOUNDS_NUV,
    INPUT_BOUNDS,
    SolverError,
    status_message,
)
from i2c_ros.solver.em import em_compiled
from i2c_ros.solver.induced import induced_compiled, induced_states
from i2c_ros.solver.mstep import alpha_update, expected_cost
from i2c_ros.solver.options import SOLVER_DEFAULTS, OptionsError, SolverOptions
from i2c_ros.solver.passes import AlphaRule, Cost, Pass, Settings, Terminal
from i2c_ros.solver.plain import forward_backward_plain
from i2c_ros.solver.policy import Policy, chi2_threshold
from i2c_ros.solver.solution import Solution
from i2c_ros.solver.squash import input_space, mapped, squash_inputs, unsquash
from i2c_ros.tasks import Task
from i2c_ros.tasks.stiffness import failure_hint
from i2c_ros.tasks.validation import check_covariance, validate_task

COMPILED_CHUNK = 32  # EM iterations per compiled call: Ctrl-C is seen between calls

__all__ = ['I2C', 'Solution', 'SolverError']


def _sqrt_factor(W: np.ndarray) -> np.ndarray:
    """``F`` with ``W = F F'`` for symmetric positive semi-definite ``W`` (``(n, rank)``)."""
    if W.shape[0] == 0:
        return np.zeros((0, 0))
    lam, V = np.linalg.eigh(0.5 * (W + W.T))
    if lam.min() < -1e-10 * max(1.0, abs(lam).max()):
        raise ValueError('cost weights must be positive semi-definite')
    keep = lam > 1e-14 * max(1.0, lam.max())
    return np.ascontiguousarray(V[:, keep] * np.sqrt(lam[keep]))


class I2C:
    """Input inference for control (method sections 2-6).

    ``options`` (:class:`~i2c_ros.solver.options.SolverOptions`, default its defaults) are
    the method's settings: there each option is declared once with its default, range or
    choices, meaning and what its zero value stands for. Keywords named as the options
    (``I2C(task, mode='feedback', alpha=1.0)``) change those of ``options``; the declaration
    validates them, so an unknown or bad one raises
    :class:`~i2c_ros.solver.options.OptionsError` (a ``ValueError``) with one reason per
    name. The other keywords are problem data and numerics, not options:
    ``input_prior_mean`` (broadcast to ``(H, nu)``; default the task's), ``unscented``
    (``alpha, beta, kappa`` of the unscented rule), ``linearize_eps`` (the central
    differences' step) and ``compiled`` (the compiled model or the numpy path; default
    compiled where the task has a compiled model). An input prior covariance matrix is task
    data (``task.with_options(input_prior_cov=...)``); the option ``input_prior_cov`` is a
    variance times identity.

    Derived once here and read by the schedules and covariance control: ``alpha0`` (the
    initial alpha, the task's where the option's 0 says so), ``alpha_ceiling`` (``inf`` for
    none: near a zero-cost optimum the expected cost is all posterior covariance, which
    scales as ``1/alpha``, so the M-step alone would grow alpha without bound, as in
    receding-horizon use once the task is solved), ``input_prior_cov`` (the ``(nu, nu)``
    matrix), ``covariance_controlled`` (the task's target terminal distribution replaces
    the terminal cost, section 6; :mod:`~i2c_ros.solver.covariance_control`) and the
    kernels' integer codes and gate threshold. ``smooth_terminal=False`` is an ablation: the
    smoother starts from the prediction of ``x_H``, so the terminal cost never reaches it,
    as in the research code's quadrature path (method section 2, step 4); the M-step still
    counts the terminal cost. The cells' posteriors are then not conditioned on it, while
    ``state_mean[-1]`` is still the terminal posterior. ``schedule``: how a cold expert-mode
    solve starts (:mod:`~i2c_ros.solver.schedule`); ``execution_gate`` and
    ``gate_per_trajectory``: the region of the expert policy's gate at run time
    (:mod:`~i2c_ros.solver.induced`). ``input_bounds`` (the task's ``input_bounds`` where
    the option's ``off`` says so): how ``[u_min, u_max]`` enter the inference
    (:data:`~i2c_ros.solver.constants.INPUT_BOUNDS`, docs/method.md "Input bounds"); under
    ``squash`` and ``smooth`` the joint posterior (``joint_mean``, ``joint_cov``, what warm
    starts shift) is over ``v``, while the policy and ``input_mean`` are over ``u``.
    """

    def __init__(self, task: Task, options: SolverOptions | None = None, *,
                 input_prior_mean: object = None,
                 unscented: tuple[float, float, float] = (1.0, 2.0, 1.0),
                 linearize_eps: float = 1e-6, compiled: bool | None = None,
                 **changes: object) -> None:
        if options is None:
            options = SOLVER_DEFAULTS
        elif not isinstance(options, SolverOptions):
            raise OptionsError({'options': f'options must be a SolverOptions, got {options!r}'})
        if changes:
            options = options.updated(changes)
        validate_task(task)
        self.task = task
        self.options = options
        self.rule = rule_id(options.inference)
        self.mode = constants.MODES[options.mode]
        self.gate = constants.GATES[options.gate]
        self.threshold = chi2_threshold(options.gate_probability, task.nx)
        self.alpha0 = float(options.resolved('alpha', task_default=task.alpha0))
        self.alpha_ceiling = float(options.resolved('alpha_max', none=math.inf))
        H, nu = task.horizon, task.nu
        mean = task.input_prior_mean if input_prior_mean is None else input_prior_mean
        mean = np.asarray(mean, dtype=float)
        try:
            self.input_prior_mean = np.broadcast_to(mean, (H, nu)).astype(float)
        except ValueError:
            raise ValueError(f'input_prior_mean must broadcast to {(H, nu)}') from None
        if not np.all(np.isfinite(self.input_prior_mean)):
            raise ValueError('input_prior_mean must be finite')
        cov = np.asarray(options.resolved('input_prior_cov', task_default=task.input_prior_cov),
                         dtype=float)
        cov = np.eye(nu) * float(cov) if cov.ndim == 0 else cov
        self.input_prior_cov = check_covariance('input_prior_cov', cov, nu)
        a, b, k = (float(v) for v in unscented)
        self.prm = np.array([a, b, k, float(linearize_eps)])
        self.covariance_controlled = options.resolved('covariance_control') is not None
        if self.covariance_controlled and task.covariance_target is None:
            raise ValueError(f'task {task.name!r} has no covariance target')
        use_compiled = task.compiled is not None if compiled is None else bool(compiled)
        if use_compiled and task.compiled is None:
            raise ValueError(f'task {task.name!r} has no compiled model')
        self.compiled = use_compiled
        self._F = _sqrt_factor(task.W)
        self._FT = _sqrt_factor(task.Qf)
        nz, nzt = task.nz, task.nzT
        constraints = task.constraint_features  # not observations (method section 5)
        self._n_obs = (nz - constraints) * H + (0 if self.covariance_controlled else
                                                nzt - constraints)
        self._x0_cov = check_covariance('x0_cov', task.x0_cov, task.nx)
        self._zstar = np.ascontiguousarray(task.z_target, dtype=float)
        self._zTstar = np.ascontiguousarray(task.zT_target, dtype=float)
        self._init_bounds(task, options)

    def _init_bounds(self, task: Task, options: SolverOptions) -> None:
        """The input bounds' code, box and (``nuv``) box-factor buffers (``input_bounds``)."""
        name = options.resolved('input_bounds', task_default=task.input_bounds)
        if name not in INPUT_BOUNDS:
            raise ValueError(f"task {task.name!r}: input_bounds must be one of "
                             f"{', '.join(INPUT_BOUNDS)}, got {name!r}")
        self.bounds = INPUT_BOUNDS[name]
        nu = task.nu
        self._lo = np.ascontiguousarray(np.broadcast_to(task.u_min, (nu,)), dtype=float)
        self._hi = np.ascontiguousarray(np.broadcast_to(task.u_max, (nu,)), dtype=float)
        factored = self.bounds in (BOUNDS_NUV, BOUNDS_ACTIVE)
        rows = task.horizon if factored else 0
        self._box_weight = box_weights(self._lo, self._hi, options.nuv_weight) \
            if factored else np.zeros(nu)
        self._margin = float(options.smooth_margin)
        self._box_mean = np.zeros((rows, nu))
        self._box_var = np.full((rows, nu), np.inf)

    @property
    def _model_noise(self) -> np.ndarray:
        return np.ascontiguousarray(self.model_noise, dtype=float)

    @property
    def model_noise(self) -> np.ndarray:
        """The planner model's process noise: zero under certainty equivalence."""
        if self.options.certainty_equivalent:
            return np.zeros_like(self.task.process_noise)
        return np.asarray(self.task.process_noise, dtype=float)

    def cold_prior(self) -> tuple[np.ndarray, np.ndarray]:
        """The iteration-one prior joint: independent state and the user's input prior."""
        task = self.task
        H, nx, n = task.horizon, task.nx, task.nx + task.nu
        pm = np.zeros((H, n))
        pm[:, nx:] = unsquash(self.input_prior_mean, self._lo, self._hi, self.bounds,
                              self._margin) if mapped(self.bounds) else self.input_prior_mean
        pS = np.zeros((H, n, n))
        pS[:, :nx, :nx] = np.eye(nx)
        pS[:, nx:, nx:] = self.input_prior_cov
        return pm, pS

    def shifted_prior(self, sol: Solution, shift: int) -> tuple[np.ndarray, np.ndarray]:
        """Warm start: the previous posterior shifted by ``shift`` cells, tail from the prior."""
        pm, pS = self.cold_prior()
        H, nx = self.task.horizon, self.task.nx
        shift = int(min(max(shift, 0), H))
        keep = min(H - shift, sol.joint_mean.shape[0] - shift)
        if keep > 0:
            pm[:keep] = sol.joint_mean[shift:shift + keep]
            pS[:keep] = sol.joint_cov[shift:shift + keep]
        pm[max(keep, 0):, :nx] = sol.state_mean[-1]
        pS[max(keep, 0):, :nx, :nx] = sol.state_cov[-1]
        return pm, pS

    def solve(self, iterations: int = 1, x0: object = None, warm_start: Solution | None = None,
              shift: int = 0, x0_cov: object = None) -> Solution:
        """Run ``iterations`` EM iterations; optionally warm-started from a shifted solution."""
        if isinstance(iterations, bool) or not isinstance(iterations, (int, np.integer)) \
                or iterations < 1:
            raise ValueError(f'iterations must be an integer >= 1, got {iterations!r}')
        task = self.task
        nx = task.nx
        x0 = np.ascontiguousarray(task.x0 if x0 is None else x0, dtype=float)
        if x0.shape != (nx,) or not np.all(np.isfinite(x0)):
            raise ValueError(f'x0 must be {nx} finite numbers')
        S0 = self._x0_cov if x0_cov is None else check_covariance('x0_cov', np.asarray(x0_cov), nx)
        S0 = np.ascontiguousarray(S0)
        if self.covariance_controlled:
            return cc.solve(self, int(iterations), x0, S0, warm_start, shift)
        if warm_start is None and self.mode == constants.EXPERT \
                and self.options.schedule != 'expert' and iterations >= 2:
            return schedule.solve(self, int(iterations), x0, S0)
        if warm_start is None:
            pm, pS = self.cold_prior()
            alpha = self.alpha0
        else:
            pm, pS = self.shifted_prior(warm_start, shift)
            alpha = warm_start.alpha
        offset = warm_start.iterations if warm_start else 0
        betas = np.array([cc.beta_schedule(it + offset)
                          for it in range(1, int(iterations) + 1)])
        buffers = Pass.empty(task.horizon, nx, task.nu)
        start = time.perf_counter()
        if self.compiled:
            alphas, costs = self._em_compiled(x0, S0, pm, pS, alpha, betas, buffers)
        else:
            alphas, costs = self._em_plain(x0, S0, pm, pS, alpha, betas, buffers)
        seconds = time.perf_counter() - start
        return self.solution(buffers, x0, S0, float(alphas[-1]), alphas, costs,
                             int(iterations) + offset, seconds, int(iterations))

    def settings(self, mode: int | None = None, noise: np.ndarray | None = None) -> Settings:
        """Inference and prior settings of a pass: this solver's, or another mode or noise."""
        return Settings(self.rule, self.prm, self.mode if mode is None else int(mode),
                        self.gate, self.threshold,
                        self._model_noise if noise is None else
                        np.ascontiguousarray(noise, dtype=float),
                        self.bounds, self._lo, self._hi, self._box_weight, self._box_mean,
                        self._box_var, self._margin)

    def cost(self, alpha: float | None = None) -> Cost:
        """Cost factors and weights of a pass; factors scaled by ``sqrt(alpha)`` when given.

        ``Qf`` is empty under covariance control: the M-step counts no terminal cost there.
        """
        task = self.task
        Qf = np.zeros((0, 0)) if self.covariance_controlled else task.Qf
        r = 1.0 if alpha is None else float(np.sqrt(alpha))
        return Cost(np.ascontiguousarray(r * self._F), self._zstar,
                    np.ascontiguousarray(r * self._FT), self._zTstar,
                    np.ascontiguousarray(task.W, float), np.ascontiguousarray(Qf, float))

    def terminal(self, target: tuple[np.ndarray, np.ndarray] | None = None) -> Terminal:
        """The terminal treatment: target fusion (covariance control) or the terminal cost."""
        task = self.task
        if self.covariance_controlled:
            kind = constants.TERMINAL_TARGET
        elif self.options.smooth_terminal:
            kind = constants.TERMINAL_COST
        else:
            kind = constants.TERMINAL_COST_UNSMOOTHED
        if target is None:
            goal = task.covariance_target
            target = (goal.mean, goal.cov) if goal is not None else \
                (np.zeros(task.nx), np.eye(task.nx))
        return Terminal(kind, np.ascontiguousarray(target[0], float),
                        np.ascontiguousarray(target[1], float))

    def run_pass(self, x0: np.ndarray, S0: np.ndarray, pm: np.ndarray, pS: np.ndarray,
                 alpha: float, beta: float, out: Pass, mode: int | None = None,
                 noise: np.ndarray | None = None,
                 target: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        """One E-step on the plain path into ``out``; raises :class:`SolverError` on failure.

        ``mode``, ``noise`` and ``target`` override this solver's prior mode, planner noise
        and covariance-control target (covariance control passes its own).
        """
        status = self._plain_pass(x0, S0, pm, pS, alpha, beta, out, mode, noise, target)
        if status != constants.OK:
            raise SolverError(self.explain(f'E-step failed: {status_message(status)}'))

    def _plain_pass(self, x0: np.ndarray, S0: np.ndarray, pm: np.ndarray, pS: np.ndarray,
                    alpha: float, beta: float, out: Pass, mode: int | None = None,
                    noise: np.ndarray | None = None,
                    target: tuple[np.ndarray, np.ndarray] | None = None) -> int:
        """:meth:`run_pass` returning the status code instead of raising.

        Under ``nuv`` and ``active`` the box factor is re-estimated from the prior
        ``(pm, pS)`` first.
        """
        task = self.task
        if self.bounds in (BOUNDS_NUV, BOUNDS_ACTIVE):
            factor = box_factor if self.bounds == BOUNDS_NUV else active_factor
            factor(np.ascontiguousarray(pm), np.ascontiguousarray(pS), task.nx, self._lo,
                   self._hi, self._box_weight, float(alpha), self._box_mean, self._box_var)
        return int(forward_backward_plain(
            task.dynamics, task.phi, task.phi_T, self.settings(mode, noise), x0, S0,
            np.ascontiguousarray(pm), np.ascontiguousarray(pS), self.cost(alpha),
            self.terminal(target), float(beta), out))

    def explain(self, message: str) -> str:
        """``message`` with the task's fastest joint when it is one for ``dt``.

        :func:`~i2c_ros.tasks.stiffness.failure_hint`: the joint, its acceleration at the
        effort limit and what to do; one line.
        """
        hint = failure_hint(self.task)
        return f'{message}; {hint}' if hint else message

    def alpha_rule(self) -> AlphaRule:
        """The M-step's settings (method section 5)."""
        return AlphaRule(self.options.alpha_adaptive, self.options.alpha_damping,
                         self.alpha_ceiling, self._n_obs)

    def _em_compiled(self, x0: np.ndarray, S0: np.ndarray, pm: np.ndarray, pS: np.ndarray,
                     alpha: float, betas: np.ndarray, out: Pass
                     ) -> tuple[np.ndarray, np.ndarray]:
        """All EM iterations in compiled calls (:func:`~i2c_ros.solver.em.em_compiled`)."""
        model = self.task.compiled
        assert model is not None
        out.ms[:] = pm
        out.Ss[:] = pS
        alphas = np.empty(betas.size + 1)
        alphas[0] = alpha
        costs = np.empty(betas.size)
        settings, cost, terminal, rule = self.settings(), self.cost(), self.terminal(), \
            self.alpha_rule()
        for i in range(0, betas.size, COMPILED_CHUNK):
            j = min(i + COMPILED_CHUNK, betas.size)
            status, it = em_compiled(*model.arguments, settings, x0, S0, cost,
                                     terminal, betas[i:j], float(alphas[i]), rule, out,
                                     alphas[i:j + 1], costs[i:j])
            if status != constants.OK:
                raise SolverError(self.explain(f'E-step failed at iteration {i + it}: '
                                               f'{status_message(status)}'))
        return alphas, costs

    def _em_plain(self, x0: np.ndarray, S0: np.ndarray, pm: np.ndarray, pS: np.ndarray,
                  alpha: float, betas: np.ndarray, out: Pass
                  ) -> tuple[np.ndarray, np.ndarray]:
        """The EM loop in Python around the task's numpy functions (same kernels, result)."""
        alphas, costs = [], []
        for it, beta in enumerate(betas, start=1):
            status = self._plain_pass(x0, S0, pm, pS, alpha, float(beta), out)
            if status != constants.OK:
                raise SolverError(self.explain(f'E-step failed: {status_message(status)} '
                                               f'(iteration {it})'))
            running, terminal = self.expected_cost(out)
            alphas.append(alpha)
            costs.append(running + (0.0 if self.covariance_controlled else terminal))
            if self.options.alpha_adaptive:
                alpha = min(alpha_update(alpha, costs[-1], self._n_obs,
                                         self.options.alpha_damping),
                            max(self.alpha_ceiling, alpha))
            pm, pS = out.ms.copy(), out.Ss.copy()
        alphas.append(alpha)
        return np.array(alphas), np.array(costs)

    def execution_policy(self, policy: Policy, x0: np.ndarray, S0: np.ndarray) -> Policy:
        """The expert policy with this solver's run-time gate (method section 4).

        ``execution_gate='induced'``: the gate region of step ``t`` is ``N(m_t, S_t +
        Sp_x(t))``, the closed-loop state distribution under the task's process noise
        (:func:`~i2c_ros.solver.induced.induced_states`) widened by the posterior's;
        ``'posterior'``: the paper's ``N(mp_x, Sp_x)``. ``gate_per_trajectory``: the gate
        probability ``p`` is the probability for the whole trajectory (union bound).
        """
        per_trajectory = self.options.gate_per_trajectory
        if self.options.execution_gate == 'induced':
            m, S = self._induced(policy, x0, S0)
            if not (np.all(np.isfinite(m)) and np.all(np.isfinite(S))):
                raise SolverError('the induced state distribution of the expert gate is not '
                                  'finite (the dynamics gave NaN or inf along the plan)')
            try:
                policy = policy.with_gate(m, S + policy.Sx, per_trajectory)
            except np.linalg.LinAlgError:
                raise SolverError('the induced state covariance of the expert gate is '
                                  'singular') from None
        elif per_trajectory:
            policy = replace(policy, per_trajectory=True)
        return policy.gated(True, self.options.gate_probability)

    def expected_cost(self, out: Pass) -> tuple[float, float]:
        """Expected running and terminal cost of a pass (the M-step's reference, section 5)."""
        task = self.task
        cost = self.cost()
        nx = task.nx

        def g(pts: np.ndarray) -> np.ndarray:
            flat = pts.reshape(-1, pts.shape[-1])
            u = flat[:, nx:]
            if mapped(self.bounds):
                u = squash_inputs(u, self._lo, self._hi, self.bounds, self._margin)
            return task.features(flat[:, :nx], u)

        return expected_cost(self.rule, self.prm, out.ms, out.Ss, out.mT, out.ST, cost.W,
                             self._zstar, cost.Qf, self._zTstar, nx, g, task.phi_T)

    def _induced(self, policy: Policy, x0: np.ndarray, S0: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
        """The closed-loop state distribution of ``policy`` on the plant (:mod:`.induced`).

        Compiled where the task has a compiled model.
        """
        task = self.task
        noise = np.ascontiguousarray(task.process_noise, dtype=float)
        model = task.compiled
        if model is None:
            return induced_states(task.dynamics, task.clip, policy.K, policy.k, x0, S0, noise)
        H, nx = policy.horizon, task.nx
        means, covs = np.empty((H, nx)), np.empty((H, nx, nx))
        ok = induced_compiled(model.dynamics, model.params, np.ascontiguousarray(policy.K),
                              np.ascontiguousarray(policy.k), np.ascontiguousarray(x0),
                              np.ascontiguousarray(S0), noise,
                              np.asarray(task.u_min, float), np.asarray(task.u_max, float),
                              means, covs)
        if not ok:
            raise SolverError('the induced state covariance of the expert gate lost '
                              'positive definiteness')
        return means, covs

    def solution(self, out: Pass, x0: np.ndarray, S0: np.ndarray, alpha: float,
                 alphas: np.ndarray, costs: np.ndarray, total_iterations: int,
                 seconds: float, iterations: int) -> Solution:
        """The :class:`Solution` of a finished pass: the policy read out of its posterior."""
        task = self.task
        nx = task.nx
        ms, Ss = out.ms.copy(), out.Ss.copy()
        Sx = Ss[:, :nx, :nx]
        Su = Ss[:, nx:, nx:]
        try:
            K, k, Sigma, Sx_inv = conditionals(ms, Ss, nx)
        except np.linalg.LinAlgError as error:
            raise SolverError(self.explain(f'the posterior state covariance is singular '
                                           f'({error}): no policy can be read out')) from None
        mu = ms[:, nx:].copy()
        if mapped(self.bounds):
            K, k, Sigma, mu, Su = input_space(K, k, Sigma, ms[:, :nx], mu, Su, self._lo,
                                              self._hi, self.bounds, self._margin)
        expert = self.mode == constants.EXPERT
        policy = Policy(K=K, k=k, Sigma=Sigma, mx=ms[:, :nx].copy(), Sx=Sx.copy(),
                        mu=mu, Su=Su.copy(), u_min=np.asarray(task.u_min),
                        u_max=np.asarray(task.u_max), expert=expert,
                        threshold=self.threshold if expert else np.inf, Sx_inv=Sx_inv)
        if self.bounds != BOUNDS_CLIP:
            policy = clamp_policy(policy, NUV_TOLERANCE if self.bounds == BOUNDS_NUV
                                  else TOLERANCE)
        if expert:
            policy = self.execution_policy(policy, x0, S0)
        state_mean = np.vstack([ms[:, :nx], out.mT[None]])
        state_cov = np.concatenate([Sx, out.ST[None]], axis=0)
        return Solution(
            policy=policy, state_mean=state_mean, state_cov=state_cov,
            input_mean=mu.copy(), input_cov=Su.copy(), input_cov_conditional=Sigma,
            joint_mean=ms, joint_cov=Ss,
            terminal_prediction=(out.mpred[-1].copy(), out.Spred[-1].copy()),
            alpha=float(alpha), alpha_history=alphas, expected_cost_history=costs,
            gate_weights=out.weight.copy(), iterations=total_iterations, seconds=seconds,
            x0=x0.copy(), x0_cov=S0.copy(), extras={'iterations_this_call': iterations})
