"""Covariance-control experiments: the paper's two figures, evaluated in closed loop.

Method sections 6 and 7; the iteration is :mod:`i2c_ros.solver.covariance_control`.

- **Linear** (``tasks.linear_covariance()``, exact inference): minimum-energy control of
  the unstable system to ``N((-5, -5), diag(2, 2))``, S setting (the planner uses the
  plant noise ``diag(0.1, 0.1)``, as the paper), ``alpha`` fixed small, FB prior. The
  closed loop of the *stochastic* policy ``u ~ N(k_t + K_t x, Sigma_{u|x,t})`` is
  propagated exactly::

      m' = A m + B (k + K m) + a,
      S' = (A + B K) S (A + B K)' + B Sigma_{u|x} B' + Sigma_eta

  from ``N(x0, Sigma_x0)``, and ``KL(N(m_H, S_H) || N(mu*, Sigma*))`` is reported for
  the policy of every iteration.
- **Pendulum** (approximate inference, cubature): cost on ``u`` only (``R = 2``,
  ``alpha = 1/300`` fixed), input prior ``N(0, 0.5)``, ``H = 100``, plant noise
  ``1e-5 I``, target ``N((0, 0), diag(1e-3, 1e-3))`` (``theta = 0`` upright). With the
  input limit ``|u| <= 2`` the terminal constraint alone cannot find a swing-up: from the
  hanging state the inference heads straight for the target and asks for ``|u|`` of
  20 and more (feasible without the limit, where it converges in about 10 iterations,
  but useless on the clipped plant), and with the limit it stalls far from the target.
  The iterations are therefore **annealed in two stages**: first the pendulum's own
  swing-up (method section 7: its cost, 200 i2c iterations) supplies a feasible prior
  trajectory - mirrored by the pendulum's symmetry ``theta -> 2 pi - theta``,
  ``u -> -u`` about the hanging state when it ends at ``2 pi`` rather than at the
  target's upright - then the minimum-energy covariance-control iterations start from
  its posterior. The closed loop is evaluated by Monte Carlo (stochastic policy,
  ``x0 ~ N(x0, Sigma_x0)``, clipped inputs, plant noise), KL of the sample moments.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from i2c_ros import tasks as task_library
from i2c_ros.tasks import CovarianceTarget, Task

if TYPE_CHECKING:
    from i2c_ros.solver.i2c import Solution

TASKS = ('linear', 'pendulum')
SCHEDULE = {'linear': 'exact', 'pendulum': 'anneal'}
"""Default terminal temperature: the hard constraint on the linear system (exact
inference), the paper's ``beta = 1 / iteration`` on the pendulum."""
LINEAR_ALPHA = 1e-3
LINEAR_ITERATIONS = 30
PENDULUM_ALPHA = 1.0 / 300.0
PENDULUM_ITERATIONS = 300
SWING_UP_ITERATIONS = 200
ROLLOUTS = 1000
FINAL_ROLLOUTS = 10000
SEED = 0


@dataclass
class CovarianceResult:
    """A covariance-control run and its closed-loop evaluation.

    ``kl_history`` closed-loop KL of the policy after each iteration; ``terminal_mean``,
    ``terminal_cov`` the closed-loop terminal moments of the final policy (exact moments
    or Monte Carlo, ``method``); ``closed_loop_mean (H+1, nx)``, ``closed_loop_cov`` its
    marginals over time; ``planned_mean``, ``planned_cov`` the posterior (inferred)
    state marginals; ``rollouts (N, H+1, nx)`` sample closed-loop trajectories (for the
    plot); ``inputs (N, H, nu)`` their applied inputs.
    """

    task: Task
    solution: Solution
    kl_history: np.ndarray
    terminal_mean: np.ndarray
    terminal_cov: np.ndarray
    closed_loop_mean: np.ndarray
    closed_loop_cov: np.ndarray
    rollouts: np.ndarray
    inputs: np.ndarray
    method: str
    seconds: float
    info: dict = field(default_factory=dict)

    @property
    def target(self) -> CovarianceTarget:
        """The target terminal distribution."""
        return target_of(self.task)

    @property
    def kl(self) -> float:
        """KL of the final closed loop to the target."""
        return gaussian_kl(self.terminal_mean, self.terminal_cov, self.target.mean,
                           self.target.cov)

    @property
    def iterations(self) -> int:
        """Covariance-control iterations run."""
        return int(self.kl_history.size)

    @property
    def planned_mean(self) -> np.ndarray:
        """Posterior state means ``(H+1, nx)``."""
        return self.solution.state_mean

    @property
    def planned_cov(self) -> np.ndarray:
        """Posterior state covariances ``(H+1, nx, nx)``."""
        return self.solution.state_cov

    def summary(self) -> dict[str, object]:
        """``{kl, terminal_mean, terminal_cov, iterations, kl_history}`` (JSON-ready)."""
        return {'kl': self.kl, 'terminal_mean': self.terminal_mean.tolist(),
                'terminal_cov': self.terminal_cov.tolist(), 'iterations': self.iterations,
                'kl_history': self.kl_history.tolist()}


def target_of(task: Task) -> CovarianceTarget:
    """The task's covariance-control target (``ValueError`` if it has none)."""
    if task.covariance_target is None:
        raise ValueError(f'task {task.name!r} has no covariance target')
    return task.covariance_target


def gaussian_kl(m0: np.ndarray, S0: np.ndarray, m1: np.ndarray, S1: np.ndarray) -> float:
    """``KL(N(m0, S0) || N(m1, S1))``."""
    m0, m1 = np.asarray(m0, float), np.asarray(m1, float)
    S0, S1 = np.asarray(S0, float), np.asarray(S1, float)
    n = m0.size
    L1 = np.linalg.inv(S1)
    d = m1 - m0
    _, logdet0 = np.linalg.slogdet(S0)
    _, logdet1 = np.linalg.slogdet(S1)
    return float(0.5 * (np.trace(L1 @ S0) + d @ L1 @ d - n + logdet1 - logdet0))


def affine_model(task: Task) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(A, B, a)`` of a task whose dynamics are ``A x + B u + a`` (checked)."""
    nx, nu = task.nx, task.nu
    zx, zu = np.zeros((1, nx)), np.zeros((1, nu))
    a = task.dynamics(zx, zu)[0]
    A = np.stack([task.dynamics(np.eye(nx)[i:i + 1], zu)[0] - a for i in range(nx)], axis=1)
    B = np.stack([task.dynamics(zx, np.eye(nu)[j:j + 1])[0] - a for j in range(nu)], axis=1)
    rng = np.random.default_rng(1)
    x, u = rng.standard_normal((4, nx)), rng.standard_normal((4, nu))
    if not np.allclose(task.dynamics(x, u), x @ A.T + u @ B.T + a, atol=1e-9):
        raise ValueError(f'task {task.name!r} is not affine (or its inputs are clipped)')
    return A, B, a


def closed_loop_moments(task: Task, K: np.ndarray, k: np.ndarray, Sigma: np.ndarray,
                        model: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
                        ) -> tuple[np.ndarray, np.ndarray]:
    """Exact closed-loop marginals ``(H+1, nx)``, ``(H+1, nx, nx)`` of a linear system.

    The stochastic policy ``u ~ N(k_t + K_t x, Sigma_t)`` on ``x' = A x + B u + a + eta``
    from ``N(x0, Sigma_x0)`` (module docstring).
    """
    A, B, a = affine_model(task) if model is None else model
    H = K.shape[0]
    m = np.empty((H + 1, task.nx))
    S = np.empty((H + 1, task.nx, task.nx))
    m[0], S[0] = task.x0, task.x0_cov
    for t in range(H):
        F = A + B @ K[t]
        m[t + 1] = A @ m[t] + B @ (k[t] + K[t] @ m[t]) + a
        s = F @ S[t] @ F.T + B @ Sigma[t] @ B.T + task.process_noise
        S[t + 1] = 0.5 * (s + s.T)
    return m, S


def monte_carlo(task: Task, K: np.ndarray, k: np.ndarray, Sigma: np.ndarray, n: int,
                seed: int = SEED) -> tuple[np.ndarray, np.ndarray]:
    """``n`` closed-loop rollouts of the stochastic policy: states and applied inputs.

    ``x0 ~ N(x0, Sigma_x0)``, ``u ~ N(k_t + K_t x, Sigma_t)`` clipped by the task,
    ``x' = f(x, u) + eta``; one seeded generator, so equal seeds give equal noise.
    """
    rng = np.random.default_rng(seed)
    H, nx, nu = K.shape[0], task.nx, task.nu
    L0 = np.linalg.cholesky(task.x0_cov)
    lam, V = np.linalg.eigh(task.process_noise)
    Lw = V * np.sqrt(np.clip(lam, 0.0, None))
    Lu = np.linalg.cholesky(0.5 * (Sigma + np.swapaxes(Sigma, 1, 2)))
    X = np.empty((n, H + 1, nx))
    U = np.empty((n, H, nu))
    X[:, 0] = task.x0 + rng.standard_normal((n, nx)) @ L0.T
    for t in range(H):
        u = k[t] + X[:, t] @ K[t].T + rng.standard_normal((n, nu)) @ Lu[t].T
        U[:, t] = task.clip(u)
        X[:, t + 1] = task.dynamics(X[:, t], U[:, t]) + rng.standard_normal((n, nx)) @ Lw.T
    return X, U


def _no_features(x: np.ndarray) -> np.ndarray:
    return np.zeros(x.shape[:-1] + (0,))


def linear_task() -> Task:
    """The linear covariance-control task of method section 7."""
    return task_library.linear_covariance()


def pendulum_task(horizon: int = 100) -> Task:
    """The pendulum variant of method section 7: cost on ``u`` only and a target.

    ``R = 2`` (the pendulum's), no state features (``Q``, ``Qf`` of size 0), input prior
    ``N(0, 0.5)``, ``alpha0 = 1/300``, plant noise ``1e-5 I``, target
    ``N((0, 0), diag(1e-3, 1e-3))``. The built-in compiled model computes the swing-up
    features, so this variant runs on the plain numpy path (``compiled=None``).
    """
    base = task_library.pendulum(horizon=horizon, process_noise=1e-5)
    return replace(
        base, name='pendulum_covariance', phi=_no_features, phi_T=_no_features,
        Q=np.zeros((0, 0)), Qf=np.zeros((0, 0)), z_target=np.zeros(1),
        zT_target=np.zeros(0), input_prior_mean=np.zeros((horizon, 1)),
        input_prior_cov=np.array([[0.5]]), alpha0=PENDULUM_ALPHA, compiled=None,
        covariance_target=CovarianceTarget(mean=np.zeros(2), cov=1e-3 * np.eye(2)))


def run_linear(iterations: int = LINEAR_ITERATIONS, alpha: float = LINEAR_ALPHA,
               schedule: str = 'exact', rollouts: int = 200, seed: int = SEED
               ) -> CovarianceResult:
    """Exact linear covariance control and its exact closed-loop moments per iteration."""
    from i2c_ros.solver.i2c import I2C

    task = linear_task()
    model = affine_model(task)
    start = time.perf_counter()
    sol = I2C(task, mode='feedback', certainty_equivalent=False, alpha=alpha,
              alpha_adaptive=False, covariance_control=schedule).solve(iterations=iterations)
    seconds = time.perf_counter() - start
    target = target_of(task)
    kls = []
    for K, k, Sigma in sol.extras['controller_history']:
        m, S = closed_loop_moments(task, K, k, Sigma, model)
        kls.append(gaussian_kl(m[-1], S[-1], target.mean, target.cov))
    pol = sol.policy
    m, S = closed_loop_moments(task, pol.K, pol.k, pol.Sigma, model)
    X, U = monte_carlo(task, pol.K, pol.k, pol.Sigma, rollouts, seed)
    return CovarianceResult(task, sol, np.array(kls), m[-1], S[-1], m, S, X, U, 'moments',
                            seconds, {'alpha': alpha, 'schedule': schedule})


def mirror(sol: Solution, about: float = np.pi) -> Solution:
    """A pendulum solution reflected by ``theta -> 2 about - theta``, ``thd, u -> -thd, -u``.

    The pendulum's dynamics (``sin(theta + pi)``, symmetric limits) and a cost on ``u``
    are invariant under this reflection about the hanging state, so it maps a swing-up
    to ``2 pi`` onto an equally good one to ``0``. Covariances are unchanged (the
    reflection is ``-I`` plus an offset).
    """
    n = sol.joint_mean.shape[1]
    off = np.zeros(n)
    off[0] = 2.0 * about
    offx = off[:2]
    return replace(sol, joint_mean=off - sol.joint_mean, state_mean=offx - sol.state_mean,
                   input_mean=-sol.input_mean, iterations=0)


def swing_up(task: Task, iterations: int = SWING_UP_ITERATIONS) -> tuple[Solution, bool]:
    """The first annealing stage: the pendulum's own swing-up ending at the target's upright.

    i2c with the swing-up cost of method section 7 (defaults: CE, expert mode, adaptive
    alpha) on the same horizon and plant noise; mirrored (:func:`mirror`) when it ends
    nearer ``2 pi - mu*_theta`` than ``mu*_theta``. Returns the solution and whether it
    was mirrored.
    """
    from i2c_ros.solver.i2c import I2C

    base = task_library.pendulum(horizon=task.horizon,
                                 process_noise=float(task.process_noise[0, 0]))
    sol = I2C(base).solve(iterations=iterations)
    theta_H, goal = float(sol.state_mean[-1, 0]), float(target_of(task).mean[0])
    if abs(2.0 * np.pi - theta_H - goal) < abs(theta_H - goal):
        return mirror(sol), True
    return replace(sol, iterations=0), False


def run_pendulum(iterations: int = PENDULUM_ITERATIONS, schedule: str = 'anneal',
                 swing_up_iterations: int = SWING_UP_ITERATIONS, rollouts: int = ROLLOUTS,
                 final_rollouts: int = FINAL_ROLLOUTS, seed: int = SEED,
                 horizon: int = 100) -> CovarianceResult:
    """Annealed nonlinear covariance control on the pendulum, Monte Carlo evaluation.

    ``kl_history`` uses ``rollouts`` samples with the same seed at every iteration; the
    final terminal moments use ``final_rollouts``.
    """
    from i2c_ros.solver.i2c import I2C

    task = pendulum_task(horizon)
    start = time.perf_counter()
    warm, mirrored = swing_up(task, swing_up_iterations)
    stage1 = time.perf_counter() - start
    solver = I2C(task, mode='feedback', certainty_equivalent=False, alpha=PENDULUM_ALPHA,
                 alpha_adaptive=False, covariance_control=schedule, compiled=False)
    sol = solver.solve(iterations=iterations, warm_start=warm)
    seconds = time.perf_counter() - start
    target = target_of(task)
    kls = []
    for K, k, Sigma in sol.extras['controller_history']:
        X, _ = monte_carlo(task, K, k, Sigma, rollouts, seed)
        xs = X[:, -1]
        kls.append(gaussian_kl(xs.mean(0), np.cov(xs.T), target.mean, target.cov))
    pol = sol.policy
    X, U = monte_carlo(task, pol.K, pol.k, pol.Sigma, final_rollouts, seed)
    mean = X.mean(axis=0)
    cov = np.einsum('nti,ntj->tij', X - mean, X - mean) / (X.shape[0] - 1)
    info = {'alpha': PENDULUM_ALPHA, 'schedule': schedule, 'mirrored': mirrored,
            'swing_up_iterations': swing_up_iterations, 'swing_up_seconds': stage1,
            'max_abs_mean_input': float(np.abs(sol.input_mean).max()),
            'saturated_fraction': float(np.mean(np.abs(U) >= task.u_max[0] - 1e-12)),
            'rollouts': rollouts, 'final_rollouts': final_rollouts}
    keep = min(X.shape[0], 200)
    return CovarianceResult(task, sol, np.array(kls), mean[-1], cov[-1], mean, cov,
                            X[:keep], U[:keep], 'monte carlo', seconds, info)


def run(task: str, iterations: int | None = None, **options: Any) -> CovarianceResult:
    """:func:`run_linear` or :func:`run_pendulum` by name (``ValueError`` otherwise)."""
    if task not in TASKS:
        raise ValueError(f"unknown task {task!r}; choose one of {', '.join(TASKS)}")
    if iterations is not None and (int(iterations) != iterations or iterations < 1):
        raise ValueError(f'iterations must be an integer >= 1, got {iterations!r}')
    fn = run_linear if task == 'linear' else run_pendulum
    kwargs = dict(options)
    if iterations is not None:
        kwargs['iterations'] = int(iterations)
    return fn(**kwargs)


def _ellipse(m: np.ndarray, S: np.ndarray, scale: float = 2.0, n: int = 64) -> np.ndarray:
    lam, V = np.linalg.eigh(0.5 * (S + S.T))
    a = np.linspace(0.0, 2.0 * np.pi, n)
    circle = np.stack([np.cos(a), np.sin(a)], axis=1)
    return m + scale * circle * np.sqrt(np.clip(lam, 0.0, None)) @ V.T


def plot(result: CovarianceResult, path: str) -> None:
    """The paper-style figure: plan with 2-sigma ellipses, rollouts, start/target; KL."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    task, target = result.task, result.target
    fig, (ax, ax_kl) = plt.subplots(1, 2, figsize=(12, 5), gridspec_kw={'width_ratios': [3, 2]})
    for x in result.rollouts[:50]:
        ax.plot(x[:, 0], x[:, 1], color='c', alpha=0.25, linewidth=0.6, linestyle='--')
    pm, pS = result.planned_mean, result.planned_cov
    ax.plot(pm[:, 0], pm[:, 1], color='g', marker='.', markersize=3, linewidth=1.2,
            label='inferred (posterior) mean')
    H = pm.shape[0] - 1
    for t in range(0, H + 1, max(H // 10, 1)):
        e = _ellipse(pm[t], pS[t])
        ax.plot(e[:, 0], e[:, 1], color='g', linewidth=0.6, alpha=0.7)
    ends = ((target.mean, target.cov, 'r', '-', 2.5, 'target N(mu*, Sigma*)'),
            (result.terminal_mean, result.terminal_cov, 'b', '--', 1.2,
             f'closed loop x_H ({result.method})'))
    for m, S, color, style, width, label in ((task.x0, task.x0_cov, 'k', '-', 1.5,
                                              'start N(x0, Sigma_x0)'),) + ends:
        e = _ellipse(m, S)
        ax.plot(e[:, 0], e[:, 1], color=color, linewidth=width, linestyle=style, label=label)
        ax.plot(*m, marker='x', color=color, markersize=8)
    ax.plot([], [], color='c', linestyle='--', label='closed-loop rollouts')
    inset = ax.inset_axes([0.62, 0.06, 0.35, 0.35])
    inset.scatter(result.rollouts[:, -1, 0], result.rollouts[:, -1, 1], s=3, color='c',
                  alpha=0.5)
    for m, S, color, style, width, _ in ends:
        e = _ellipse(m, S)
        inset.plot(e[:, 0], e[:, 1], color=color, linewidth=width, linestyle=style)
    inset.set_title('x_H, 2-sigma', fontsize=7)
    inset.tick_params(labelsize=6)
    names = task.state_names or ('x0', 'x1')
    ax.set_xlabel(names[0])
    ax.set_ylabel(names[1])
    ax.set_title(f'{task.name}: 2-sigma ellipses, stochastic policy in closed loop')
    ax.legend(fontsize=8, loc='upper left')
    ax.grid(alpha=0.3)
    kl = np.maximum(result.kl_history, 1e-16)
    ax_kl.semilogy(np.arange(1, kl.size + 1), kl, color='k')
    ax_kl.set_xlabel('iteration')
    how = 'exact moments' if result.method == 'moments' else \
        f"Monte Carlo, {result.info.get('rollouts')} rollouts"
    ax_kl.set_ylabel(f'KL(closed loop x_H || target), {how}')
    final = 'exact' if result.method == 'moments' else \
        f"{result.info.get('final_rollouts')} rollouts"
    ax_kl.set_title(f'closed-loop KL per iteration; final {result.kl:.2e} ({final})')
    ax_kl.grid(alpha=0.3, which='both')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
