"""The i2c EM loop: E-step, M-step for alpha, prior update and warm start.

Method page sections 2 (E-step), 4 (settings and the expert controller), 5 (M-step and
the prior update between iterations) and 6 (covariance control). The public contract::

    sol = I2C(task, inference='cubature', mode='feedback', certainty_equivalent=True,
              alpha=1.0, alpha_adaptive=False, input_prior_mean=0.0,
              input_prior_cov=1e8).solve(iterations=1)
    sol.policy.K, sol.policy.k
"""
from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from i2c_ros.inference.rules import rule_id
from i2c_ros.policy import Policy, chi2_threshold
from i2c_ros.solver import covariance_control as cc
from i2c_ros.solver import estep
from i2c_ros.solver.covariance_control import beta_schedule
from i2c_ros.solver.mstep import alpha_update, compiled_features, expected_cost
from i2c_ros.tasks import Task

COMPILED_CHUNK = 32  # EM iterations per compiled call: Ctrl-C is seen between calls


class SolverError(RuntimeError):
    """The E-step met a non-positive-definite covariance or a non-finite value."""


def _choice(kind: str, value: str, table: dict[str, int]) -> int:
    try:
        return table[value]
    except (KeyError, TypeError):
        raise ValueError(f"unknown {kind} {value!r}; choose one of {', '.join(table)}") from None


def _sqrt_factor(W: np.ndarray) -> np.ndarray:
    """``F`` with ``W = F F'`` for symmetric positive semi-definite ``W`` (``(n, rank)``)."""
    if W.shape[0] == 0:
        return np.zeros((0, 0))
    lam, V = np.linalg.eigh(0.5 * (W + W.T))
    if lam.min() < -1e-10 * max(1.0, abs(lam).max()):
        raise ValueError('cost weights must be positive semi-definite')
    keep = lam > 1e-14 * max(1.0, lam.max())
    return np.ascontiguousarray(V[:, keep] * np.sqrt(lam[keep]))


def _check_cov(name: str, S: np.ndarray, n: int, definite: bool = True) -> np.ndarray:
    S = np.asarray(S, dtype=float)
    if S.shape != (n, n):
        raise ValueError(f'{name} must have shape {(n, n)}, got {S.shape}')
    if not np.all(np.isfinite(S)) or not np.allclose(S, S.T, rtol=1e-9, atol=1e-12):
        raise ValueError(f'{name} must be finite and symmetric')
    lam = np.linalg.eigvalsh(S)
    if (lam.min() <= 0.0) if definite else (lam.min() < -1e-12 * max(1.0, lam.max())):
        kind = 'positive definite' if definite else 'positive semi-definite'
        raise ValueError(f'{name} must be {kind} (smallest eigenvalue {lam.min():.3g})')
    return S


def validate_task(task: Task) -> None:
    """Raise ``ValueError`` with a clear reason when a task is malformed."""
    H, nx, nu = task.horizon, task.nx, task.nu
    if isinstance(H, bool) or not isinstance(H, (int, np.integer)) or H < 1:
        raise ValueError(f'horizon must be an integer >= 1, got {H!r}')
    if np.shape(task.x0) != (nx,) or not np.all(np.isfinite(task.x0)):
        raise ValueError(f'x0 must be {nx} finite numbers')
    _check_cov('x0_cov', task.x0_cov, nx)
    _check_cov('process_noise', task.process_noise, nx, definite=False)
    if np.shape(task.input_prior_mean) != (H, nu):
        raise ValueError(f'input_prior_mean must have shape {(H, nu)}')
    _check_cov('input_prior_cov', task.input_prior_cov, nu)
    if np.shape(task.z_target) != (task.nz,) or np.shape(task.zT_target) != (task.nzT,):
        raise ValueError('z_target/zT_target do not match the feature weights Q, R, Qf')
    if np.any(np.asarray(task.u_min) > np.asarray(task.u_max)):
        raise ValueError('u_min must not exceed u_max')


@dataclass
class Solution:
    """The result of :meth:`I2C.solve`: arrays over the horizon and the EM history."""

    policy: Policy
    state_mean: np.ndarray          # (H+1, nx) posterior means of x_0..x_H
    state_cov: np.ndarray           # (H+1, nx, nx)
    input_mean: np.ndarray          # (H, nu)
    input_cov: np.ndarray           # (H, nu, nu) posterior input marginal
    input_cov_conditional: np.ndarray  # (H, nu, nu) Sigma_{u|x}
    joint_mean: np.ndarray          # (H, n) posterior joint [x; u]
    joint_cov: np.ndarray           # (H, n, n)
    terminal_prediction: tuple[np.ndarray, np.ndarray]  # forward prediction of x_H
    alpha: float
    alpha_history: np.ndarray       # alpha used by each iteration, then the final one
    expected_cost_history: np.ndarray  # expected cost under each iteration's posterior
    gate_weights: np.ndarray        # (H,) w of the last E-step's joint prior
    iterations: int
    seconds: float
    x0: np.ndarray
    x0_cov: np.ndarray
    extras: dict = field(default_factory=dict)

    @property
    def ms_per_iteration(self) -> float:
        """Mean wall time of one EM iteration in milliseconds."""
        return 1e3 * self.seconds / max(self.iterations, 1)

    @property
    def expected_cost(self) -> float:
        """Expected cost under the final posterior."""
        return float(self.expected_cost_history[-1]) if self.expected_cost_history.size else \
            float('nan')


class I2C:
    """Input inference for control (method page sections 2-6).

    Options: ``inference`` in ``linearize|cubature|unscented``; ``mode`` in
    ``open_loop|feedback|expert``; ``certainty_equivalent`` (CE: the planner's model
    has no process noise; S otherwise); ``alpha`` (initial, default the task's),
    ``alpha_adaptive`` and ``alpha_damping`` ``c`` (M-step, section 5) with an optional
    ceiling ``alpha_max`` (near a zero-cost optimum the expected cost is all posterior
    covariance, which scales as ``1/alpha``, so the M-step alone would grow alpha without
    bound, as in receding-horizon use once the task is solved); the input prior;
    ``gate`` in ``chi2|soft`` and ``p`` for the expert (sections 2 and 4);
    ``covariance_control`` uses the task's target terminal distribution (section 6):
    ``True``/``'anneal'`` with ``beta = 1 / iteration``, ``'exact'`` with ``beta = 0``
    (:mod:`~i2c_ros.solver.covariance_control` has the iteration and its derivation).
    ``smooth_terminal=False`` is an ablation: the smoother starts from the prediction of
    ``x_H``, so the terminal cost never reaches it, as in the research code's quadrature
    path (method section 2, step 4); the M-step still counts the terminal cost. The cells'
    posteriors are then not conditioned on it, while ``state_mean[-1]`` is still the
    terminal posterior.
    """

    def __init__(self, task: Task, inference: str = 'cubature', mode: str = 'expert',
                 certainty_equivalent: bool = True, alpha: float | None = None,
                 alpha_adaptive: bool = True, alpha_damping: float = 0.95,
                 alpha_max: float = np.inf,
                 input_prior_mean: object = None, input_prior_cov: object = None,
                 gate: str = 'soft', p: float = 0.95, unscented: tuple = (1.0, 2.0, 1.0),
                 linearize_eps: float = 1e-6, covariance_control: bool | str = False,
                 smooth_terminal: bool = True, compiled: bool | None = None) -> None:
        validate_task(task)
        self.task = task
        self.rule = rule_id(inference)
        self.inference = inference
        self.mode_name = mode
        self.mode = _choice('mode', mode, estep.MODES)
        self.gate = _choice('gate', gate, estep.GATES)
        self.p = float(p)
        self.threshold = chi2_threshold(self.p, task.nx)
        self.certainty_equivalent = bool(certainty_equivalent)
        alpha = task.alpha0 if alpha is None else alpha
        if not np.isfinite(alpha) or alpha <= 0.0:
            raise ValueError(f'alpha must be a positive number, got {alpha!r}')
        self.alpha0 = float(alpha)
        self.alpha_adaptive = bool(alpha_adaptive)
        if not 0.0 <= alpha_damping <= 1.0:
            raise ValueError(f'alpha_damping must be in [0, 1], got {alpha_damping}')
        self.alpha_damping = float(alpha_damping)
        if not alpha_max > 0.0:
            raise ValueError(f'alpha_max must be positive, got {alpha_max}')
        self.alpha_max = float(alpha_max)
        H, nu = task.horizon, task.nu
        mean = task.input_prior_mean if input_prior_mean is None else input_prior_mean
        mean = np.asarray(mean, dtype=float)
        try:
            self.input_prior_mean = np.broadcast_to(mean, (H, nu)).astype(float)
        except ValueError:
            raise ValueError(f'input_prior_mean must broadcast to {(H, nu)}') from None
        cov = task.input_prior_cov if input_prior_cov is None else input_prior_cov
        cov = np.asarray(cov, dtype=float)
        cov = np.eye(nu) * float(cov) if cov.ndim == 0 else cov
        self.input_prior_cov = _check_cov('input_prior_cov', cov, nu)
        if not np.all(np.isfinite(self.input_prior_mean)):
            raise ValueError('input_prior_mean must be finite')
        a, b, k = (float(v) for v in unscented)
        self.prm = np.array([a, b, k, float(linearize_eps)])
        if covariance_control and task.covariance_target is None:
            raise ValueError(f'task {task.name!r} has no covariance target')
        if isinstance(covariance_control, str):
            _choice('covariance_control', covariance_control, dict.fromkeys(cc.SCHEDULES, 0))
        self.covariance_schedule = covariance_control if isinstance(covariance_control, str) \
            else 'anneal'
        self.covariance_control = bool(covariance_control)
        self.smooth_terminal = bool(smooth_terminal)
        if self.covariance_control and not self.smooth_terminal:
            raise ValueError('smooth_terminal=False applies to the terminal cost, '
                             'not to covariance control')
        use_compiled = task.compiled is not None if compiled is None else bool(compiled)
        if use_compiled and task.compiled is None:
            raise ValueError(f'task {task.name!r} has no compiled model')
        self.compiled = use_compiled
        self._F = _sqrt_factor(task.W)
        self._FT = _sqrt_factor(task.Qf)
        nz, nzt = task.nz, task.nzT
        self._n_obs = nz * H + (0 if self.covariance_control else nzt)
        self._x0_cov = _check_cov('x0_cov', task.x0_cov, task.nx)
        self._zstar = np.ascontiguousarray(task.z_target, dtype=float)
        self._zTstar = np.ascontiguousarray(task.zT_target, dtype=float)

    @property
    def _model_noise(self) -> np.ndarray:
        return np.ascontiguousarray(self.model_noise, dtype=float)

    @property
    def model_noise(self) -> np.ndarray:
        """The planner model's process noise: zero under certainty equivalence."""
        return np.zeros_like(self.task.process_noise) if self.certainty_equivalent else \
            np.asarray(self.task.process_noise, dtype=float)

    def cold_prior(self) -> tuple[np.ndarray, np.ndarray]:
        """The iteration-one prior joint: independent state and the user's input prior."""
        task = self.task
        H, nx, n = task.horizon, task.nx, task.nx + task.nu
        pm = np.zeros((H, n))
        pm[:, nx:] = self.input_prior_mean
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
        x0 = np.asarray(task.x0 if x0 is None else x0, dtype=float)
        if x0.shape != (nx,) or not np.all(np.isfinite(x0)):
            raise ValueError(f'x0 must be {nx} finite numbers')
        S0 = self._x0_cov if x0_cov is None else _check_cov('x0_cov', x0_cov, nx)
        if self.covariance_control:
            return cc.solve(self, int(iterations), x0, S0, warm_start, shift)
        if warm_start is None:
            pm, pS = self.cold_prior()
            alpha = self.alpha0
        else:
            pm, pS = self.shifted_prior(warm_start, shift)
            alpha = warm_start.alpha
        offset = warm_start.iterations if warm_start else 0
        betas = np.array([beta_schedule(it + offset) for it in range(1, int(iterations) + 1)])
        buffers = estep.Pass.empty(task.horizon, nx, task.nu)
        start = time.perf_counter()
        if self.compiled:
            alphas, costs = self._em_compiled(x0, S0, pm, pS, alpha, betas, buffers)
        else:
            alphas, costs = self._em_plain(x0, S0, pm, pS, alpha, betas, buffers)
        seconds = time.perf_counter() - start
        return self._solution(buffers, x0, S0, float(alphas[-1]), alphas, costs,
                              int(iterations) + offset, seconds, int(iterations))

    def _terminal_args(self) -> tuple[int, np.ndarray, np.ndarray]:
        task = self.task
        target = task.covariance_target
        if self.covariance_control:
            terminal = estep.TERMINAL_TARGET
        elif self.smooth_terminal:
            terminal = estep.TERMINAL_COST
        else:
            terminal = estep.TERMINAL_COST_UNSMOOTHED
        tm = target.mean if target is not None else np.zeros(task.nx)
        tS = target.cov if target is not None else np.eye(task.nx)
        return terminal, np.ascontiguousarray(tm, float), np.ascontiguousarray(tS, float)

    def _cost_weights(self) -> tuple[np.ndarray, np.ndarray]:
        """Running weight ``W`` and terminal ``Qf`` of the M-step (``Qf`` empty: none)."""
        task = self.task
        Qf = np.zeros((0, 0)) if self.covariance_control else task.Qf
        return np.ascontiguousarray(task.W, float), np.ascontiguousarray(Qf, float)

    @staticmethod
    def _failed(status: int, iteration: int) -> SolverError:
        what = 'a covariance lost positive definiteness' if status == estep.NOT_PD \
            else 'the posterior became non-finite'
        return SolverError(f'E-step failed at iteration {iteration}: {what}')

    def _em_compiled(self, x0: np.ndarray, S0: np.ndarray, pm: np.ndarray, pS: np.ndarray,
                     alpha: float, betas: np.ndarray, out: estep.Pass
                     ) -> tuple[np.ndarray, np.ndarray]:
        """All EM iterations in one compiled call (:func:`estep.em_compiled`)."""
        task = self.task
        c = task.compiled
        terminal, tm, tS = self._terminal_args()
        W, Qf = self._cost_weights()
        out.ms[:] = pm
        out.Ss[:] = pS
        alphas = np.empty(betas.size + 1)
        alphas[0] = alpha
        costs = np.empty(betas.size)
        params = np.ascontiguousarray(c.params, float)
        x0, S0, noise = np.ascontiguousarray(x0), np.ascontiguousarray(S0), self._model_noise
        for i in range(0, betas.size, COMPILED_CHUNK):
            j = min(i + COMPILED_CHUNK, betas.size)
            status, it = estep.em_compiled(
                c.model_id, params, self.rule, self.prm, self.mode, self.gate,
                self.threshold, x0, S0, self._F, self._zstar, self._FT, self._zTstar, noise,
                terminal, tm, tS, betas[i:j], W, Qf, float(alphas[i]), self.alpha_adaptive,
                self.alpha_damping, self.alpha_max, self._n_obs, out.mf, out.Sf, out.mpred,
                out.Spred, out.gain, out.ms, out.Ss, out.mT, out.ST, out.weight,
                alphas[i:j + 1], costs[i:j])
            if status != estep.OK:
                raise self._failed(status, i + it)
        return alphas, costs

    def _em_plain(self, x0: np.ndarray, S0: np.ndarray, pm: np.ndarray, pS: np.ndarray,
                  alpha: float, betas: np.ndarray, out: estep.Pass
                  ) -> tuple[np.ndarray, np.ndarray]:
        """The EM loop in Python around user numpy dynamics (same kernels, same result)."""
        alphas, costs = [], []
        for it, beta in enumerate(betas, start=1):
            status = self._estep(x0, S0, pm, pS, alpha, float(beta), out)
            if status != estep.OK:
                raise self._failed(status, it)
            running, terminal = self._expected_cost(out)
            alphas.append(alpha)
            costs.append(running + (0.0 if self.covariance_control else terminal))
            if self.alpha_adaptive:
                alpha = min(alpha_update(alpha, costs[-1], self._n_obs, self.alpha_damping),
                            max(self.alpha_max, alpha))
            pm, pS = out.ms.copy(), out.Ss.copy()
        alphas.append(alpha)
        return np.array(alphas), np.array(costs)

    def _estep(self, x0: np.ndarray, S0: np.ndarray, pm: np.ndarray, pS: np.ndarray,
               alpha: float, beta: float, out: estep.Pass) -> int:
        """One E-step of the plain path (:func:`estep.forward_backward_plain`)."""
        task = self.task
        Fa = np.ascontiguousarray(np.sqrt(alpha) * self._F)
        FaT = np.ascontiguousarray(np.sqrt(alpha) * self._FT)
        terminal, tm, tS = self._terminal_args()
        return estep.forward_backward_plain(
            task.dynamics, task.phi, task.phi_T, self.rule, self.prm, self.mode, self.gate,
            self.threshold, x0, S0, np.ascontiguousarray(pm), np.ascontiguousarray(pS), Fa,
            self._zstar, FaT, self._zTstar, self._model_noise, terminal, tm, tS, float(beta),
            out)

    def _features(self) -> Callable[[np.ndarray], np.ndarray]:
        """``g`` on joint points ``(..., n)`` for the M-step: compiled or the task's numpy."""
        task = self.task
        nx = task.nx
        if self.compiled:
            c = task.compiled

            def g(pts: np.ndarray) -> np.ndarray:
                return compiled_features(c.model_id, c.params, nx, pts, task.nphi)
        else:
            def g(pts: np.ndarray) -> np.ndarray:
                flat = pts.reshape(-1, pts.shape[-1])
                return task.features(flat[:, :nx], flat[:, nx:])
        return g

    def _expected_cost(self, out: estep.Pass) -> tuple[float, float]:
        """Expected running and terminal cost of a pass (the M-step's reference computation)."""
        task = self.task
        W, Qf = self._cost_weights()
        return expected_cost(self.rule, self.prm, out.ms, out.Ss, out.mT, out.ST, W,
                             self._zstar, Qf, self._zTstar, task.nx, self._features(),
                             task.phi_T)

    def _controller(self, ms: np.ndarray, Ss: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``K, k, Sigma_{u|x}, Sp_x^-1`` of every cell (method section 2, "Controller")."""
        H, nx, nu = self.task.horizon, self.task.nx, self.task.nu
        K, k = np.empty((H, nu, nx)), np.empty((H, nu))
        Sigma, Sx_inv = np.empty((H, nu, nu)), np.empty((H, nx, nx))
        if estep.controller(ms, Ss, nx, K, k, Sigma, Sx_inv):
            return K, k, Sigma, Sx_inv
        Sx, Sux, Su = Ss[:, :nx, :nx], Ss[:, nx:, :nx], Ss[:, nx:, nx:]
        K = np.swapaxes(np.linalg.solve(Sx, np.swapaxes(Sux, 1, 2)), 1, 2)
        k = ms[:, nx:] - np.einsum('tij,tj->ti', K, ms[:, :nx])
        Sigma = Su - np.einsum('tij,tkj->tik', K, Sux)
        Sigma = 0.5 * (Sigma + np.swapaxes(Sigma, 1, 2))
        return K, k, Sigma, np.linalg.inv(Sx)

    def _solution(self, out: estep.Pass, x0: np.ndarray, S0: np.ndarray, alpha: float,
                  alphas: np.ndarray, costs: np.ndarray, total_iterations: int,
                  seconds: float, iterations: int) -> Solution:
        task = self.task
        nx = task.nx
        ms, Ss = out.ms.copy(), out.Ss.copy()
        Sx = Ss[:, :nx, :nx]
        Su = Ss[:, nx:, nx:]
        K, k, Sigma, Sx_inv = self._controller(ms, Ss)
        expert = self.mode == estep.EXPERT
        policy = Policy(K=K, k=k, Sigma=Sigma, mx=ms[:, :nx].copy(), Sx=Sx.copy(),
                        mu=ms[:, nx:].copy(), Su=Su.copy(), u_min=np.asarray(task.u_min),
                        u_max=np.asarray(task.u_max), expert=expert,
                        threshold=self.threshold if expert else np.inf, Sx_inv=Sx_inv)
        state_mean = np.vstack([ms[:, :nx], out.mT[None]])
        state_cov = np.concatenate([Sx, out.ST[None]], axis=0)
        return Solution(
            policy=policy, state_mean=state_mean, state_cov=state_cov,
            input_mean=ms[:, nx:].copy(), input_cov=Su.copy(), input_cov_conditional=Sigma,
            joint_mean=ms, joint_cov=Ss,
            terminal_prediction=(out.mpred[-1].copy(), out.Spred[-1].copy()),
            alpha=float(alpha), alpha_history=alphas, expected_cost_history=costs,
            gate_weights=out.weight.copy(), iterations=total_iterations, seconds=seconds,
            x0=x0.copy(), x0_cov=S0.copy(), extras={'iterations_this_call': iterations})
