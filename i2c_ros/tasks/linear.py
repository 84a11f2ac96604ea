"""Linear tasks: any linear system with a quadratic cost, and linear covariance control.

Method section 7 ("Linear covariance control") and the LQ test of section 2. The
model is compiled (:mod:`~i2c_ros.tasks.model`); the task's numpy functions derive from it.
"""
from __future__ import annotations

import numpy as np

from i2c_ros.numerics.jit import leaf
from i2c_ros.tasks.model import CompiledModel, batch_dynamics, batch_features
from i2c_ros.tasks.task import CovarianceTarget, Task


def _matrix(name: str, value: object, shape: tuple[int, int]) -> np.ndarray:
    m = np.atleast_2d(np.asarray(value, dtype=float))
    if m.shape != shape:
        raise ValueError(f'{name} must have shape {shape}, got {m.shape}')
    if not np.all(np.isfinite(m)):
        raise ValueError(f'{name} must be finite')
    return m


def _vector(name: str, value: object, n: int) -> np.ndarray:
    v = np.asarray(value, dtype=float).reshape(-1)
    if v.size == 1 and n > 1:
        v = np.full(n, float(v[0]))
    if v.shape != (n,):
        raise ValueError(f'{name} must have {n} entries, got {v.size}')
    return v


def _covariance(name: str, value: object, n: int) -> np.ndarray:
    v = np.asarray(value, dtype=float)
    m = np.eye(n) * float(v) if v.ndim == 0 else _matrix(name, v, (n, n))
    if not np.allclose(m, m.T, atol=1e-12 * max(1.0, np.abs(m).max())):
        raise ValueError(f'{name} must be symmetric')
    return m


def linear_params(A: np.ndarray, B: np.ndarray, a: np.ndarray, u_min: np.ndarray,
                  u_max: np.ndarray) -> np.ndarray:
    """``[nx, nu, A (row-major), B (row-major), a, u_min, u_max]``."""
    nx, nu = B.shape
    return np.concatenate([[nx, nu], A.ravel(), B.ravel(), a, u_min, u_max])


@leaf
def linear_step(p: np.ndarray, x: np.ndarray, u: np.ndarray, out: np.ndarray) -> None:
    """``x' = A x + B clip(u) + a`` with the layout of :func:`linear_params`."""
    nx, nu = int(p[0]), int(p[1])
    o_a = 2
    o_b = o_a + nx * nx
    o_c = o_b + nx * nu
    o_lo = o_c + nx
    o_hi = o_lo + nu
    for b in range(x.shape[0]):
        for i in range(nx):
            acc = p[o_c + i]
            for j in range(nx):
                acc += p[o_a + i * nx + j] * x[b, j]
            for j in range(nu):
                uc = min(max(u[b, j], p[o_lo + j]), p[o_hi + j])
                acc += p[o_b + i * nu + j] * uc
            out[b, i] = acc


@leaf
def identity_features(p: np.ndarray, x: np.ndarray, out: np.ndarray) -> None:
    """``phi(x) = x``."""
    for b in range(x.shape[0]):
        for i in range(x.shape[1]):
            out[b, i] = x[b, i]


@leaf
def no_features(p: np.ndarray, x: np.ndarray, out: np.ndarray) -> None:
    """No state features (a cost on the inputs only)."""


def linear_model(A: np.ndarray, B: np.ndarray, a: np.ndarray, u_min: np.ndarray,
                 u_max: np.ndarray, state_features: bool) -> CompiledModel:
    """The compiled linear model, with ``phi(x) = x`` or no state features."""
    features = identity_features if state_features else no_features
    return CompiledModel(linear_step, features, features, linear_params(A, B, a, u_min, u_max))


def linear_quadratic(A: object, B: object, Q: object, R: object, Qf: object, horizon: int,
                     x0: object, x0_cov: object = 1e-6, process_noise: object = 0.0,
                     x_goal: object = 0.0, affine: object = 0.0,
                     u_min: object = -np.inf, u_max: object = np.inf,
                     input_prior_mean: object = 0.0, input_prior_cov: object = 1e8,
                     alpha0: float = 1.0, dt: float = 1.0, name: str = 'linear_quadratic',
                     ) -> Task:
    """Linear system ``x' = A x + B u + a`` with cost ``(x-x_g)'Q(x-x_g) + u'Ru`` and ``Qf``.

    Defaults: no process noise, an uninformative input prior ``N(0, 1e8 I)``, no input
    limits. ``horizon`` must be at least 1.
    """
    A = np.atleast_2d(np.asarray(A, dtype=float))
    if A.ndim != 2 or A.shape[0] != A.shape[1]:
        raise ValueError(f'A must be square, got shape {A.shape}')
    nx = A.shape[0]
    B = np.asarray(B, dtype=float)
    B = B.reshape(nx, -1) if B.ndim < 2 else B
    B = _matrix('B', B, (nx, B.shape[1]))
    nu = B.shape[1]
    if isinstance(horizon, bool) or not isinstance(horizon, (int, np.integer)) or horizon < 1:
        raise ValueError(f'horizon must be an integer >= 1, got {horizon!r}')
    Qm = _covariance('Q', Q, nx)
    Rm = _covariance('R', R, nu)
    Qfm = _covariance('Qf', Qf, nx)
    x0v = _vector('x0', x0, nx)
    goal = _vector('x_goal', x_goal, nx)
    a = _vector('affine', affine, nx)
    lo, hi = _vector('u_min', u_min, nu), _vector('u_max', u_max, nu)
    mean = np.asarray(input_prior_mean, dtype=float)
    mean = np.broadcast_to(mean, (horizon, nu)).copy() if mean.ndim < 2 else mean
    if mean.shape != (horizon, nu):
        raise ValueError(f'input_prior_mean must broadcast to {(horizon, nu)}')
    z_target = np.concatenate([goal, np.zeros(nu)])
    model = linear_model(A, B, a, lo, hi, True)
    phi = batch_features(model, nx)
    return Task(
        name=name, nx=nx, nu=nu, dt=dt, horizon=int(horizon), x0=x0v,
        x0_cov=_covariance('x0_cov', x0_cov, nx),
        process_noise=_covariance('process_noise', process_noise, nx),
        u_min=lo, u_max=hi, dynamics=batch_dynamics(model, nx), phi=phi, phi_T=phi,
        z_target=z_target, zT_target=goal.copy(),
        Q=Qm, R=Rm, Qf=Qfm, input_prior_mean=mean,
        input_prior_cov=_covariance('input_prior_cov', input_prior_cov, nu),
        alpha0=float(alpha0),
        state_names=tuple(f'x{i}' for i in range(nx)),
        joint_names=tuple(f'joint{i}' for i in range(nx)),
        actuated_joints=tuple(f'input{i}' for i in range(nu)),
        compiled=model,
    )


def linear_covariance(horizon: int = 50, alpha0: float = 1e-2) -> Task:
    """The unstable linear covariance-control system of method section 7.

    Minimum-energy cost (``R = 1`` on ``u`` only), input prior ``N(0, 100)``, target
    terminal distribution ``N((-5, -5), diag(2, 2))``.
    """
    A = np.array([[1.05, 0.0], [0.05, 1.01]])
    B = np.array([[0.1], [0.0]])
    x_goal = np.array([-5.0, -5.0])
    a = x_goal - A @ x_goal
    lo, hi = np.array([-np.inf]), np.array([np.inf])
    model = linear_model(A, B, a, lo, hi, False)
    phi = batch_features(model, 0)
    return Task(
        name='linear_covariance', nx=2, nu=1, dt=1.0, horizon=horizon,
        x0=np.array([5.0, 5.0]), x0_cov=np.diag([0.1, 5.0]),
        process_noise=np.diag([0.1, 0.1]), u_min=lo, u_max=hi,
        dynamics=batch_dynamics(model, 2), phi=phi, phi_T=phi,
        z_target=np.zeros(1), zT_target=np.zeros(0), Q=np.zeros((0, 0)),
        R=np.array([[1.0]]), Qf=np.zeros((0, 0)),
        input_prior_mean=np.zeros((horizon, 1)), input_prior_cov=np.array([[100.0]]),
        alpha0=alpha0, state_names=('x0', 'x1'), joint_names=('joint0', 'joint1'),
        actuated_joints=('input0',),
        covariance_target=CovarianceTarget(mean=x_goal.copy(), cov=np.diag([2.0, 2.0])),
        compiled=model,
    )
