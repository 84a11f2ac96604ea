"""Checks of a task before any solve: every field's shape and value, and its functions run once.

A task is the problem of method section 1 (cost on features ``[phi(x); u]`` with
``blkdiag(Q, R)`` and a terminal ``Qf``) with the plant of section 7. A user's task is
checked field by field, then its dynamics and features are evaluated once on a small
batch about ``x0`` (and at the input limits) and checked for shape and finiteness, so
that a wrong task fails with a message naming the field rather than inside the E-step.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from i2c_ros.tasks.task import Task

BATCH = 5


class TaskError(ValueError):
    """A task (or a task plugin) that cannot be used; the message names what is wrong."""


def check_covariance(name: str, value: Any, n: int, definite: bool = True) -> np.ndarray:
    """``S`` as an ``(n, n)`` symmetric (semi-)definite matrix, or :class:`TaskError`."""
    S: np.ndarray = np.asarray(value, dtype=float)
    if S.shape != (n, n):
        raise TaskError(f'{name} must have shape {(n, n)}, got {S.shape}')
    if not np.all(np.isfinite(S)) or not np.allclose(S, S.T, rtol=1e-9, atol=1e-12):
        raise TaskError(f'{name} must be finite and symmetric')
    lam = np.linalg.eigvalsh(S) if n else np.ones(1)
    if (lam.min() <= 0.0) if definite else (lam.min() < -1e-12 * max(1.0, lam.max())):
        kind = 'positive definite' if definite else 'positive semi-definite'
        raise TaskError(f'{name} must be {kind} (smallest eigenvalue {lam.min():.3g})')
    return S


def _shape(name: str, value: Any, shape: tuple[int, ...]) -> None:
    if np.shape(value) != shape:
        raise TaskError(f'{name} must have shape {shape}, got {np.shape(value)}')
    if not np.all(np.isfinite(np.asarray(value, dtype=float))):
        raise TaskError(f'{name} must be finite')


def _fields(task: Task) -> None:
    H, nx, nu = task.horizon, task.nx, task.nu
    if isinstance(H, bool) or not isinstance(H, (int, np.integer)) or H < 1:
        raise TaskError(f'horizon must be an integer >= 1, got {H!r}')
    for name, n in (('nx', nx), ('nu', nu)):
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise TaskError(f'{name} must be an integer >= 1, got {n!r}')
    if not (isinstance(task.dt, (int, float)) and np.isfinite(task.dt) and task.dt > 0):
        raise TaskError(f'dt must be a positive number, got {task.dt!r}')
    if np.shape(task.x0) != (nx,) or not np.all(np.isfinite(task.x0)):
        raise TaskError(f'x0 must be {nx} finite numbers')
    check_covariance('x0_cov', task.x0_cov, nx)
    check_covariance('process_noise', task.process_noise, nx, definite=False)
    for name in ('Q', 'R', 'Qf'):
        W = np.asarray(getattr(task, name), dtype=float)
        if W.ndim != 2 or W.shape[0] != W.shape[1]:
            raise TaskError(f'{name} must be a square matrix, got shape {W.shape}')
    if np.shape(task.R) != (nu, nu):
        raise TaskError(f'R must have shape {(nu, nu)}, got {np.shape(task.R)}')
    for name in ('Q', 'R', 'Qf'):
        W = np.asarray(getattr(task, name), dtype=float)
        check_covariance(name, W, W.shape[0], definite=False)
    _shape('z_target', task.z_target, (task.nz,))
    _shape('zT_target', task.zT_target, (task.nzT,))
    for name in ('u_min', 'u_max'):
        if np.shape(getattr(task, name)) != (nu,):
            raise TaskError(f'{name} must have shape {(nu,)}, got {np.shape(getattr(task, name))}')
        if np.any(np.isnan(np.asarray(getattr(task, name), dtype=float))):
            raise TaskError(f'{name} must not be NaN')
    if np.any(np.asarray(task.u_min) > np.asarray(task.u_max)):
        raise TaskError('u_min must not exceed u_max')
    _shape('input_prior_mean', task.input_prior_mean, (H, nu))
    check_covariance('input_prior_cov', task.input_prior_cov, nu)
    if not (np.isfinite(task.alpha0) and task.alpha0 > 0):
        raise TaskError(f'alpha0 must be a positive number, got {task.alpha0!r}')
    for name in ('angle_indices',) + (('upright_index',) if task.upright_index is not None
                                      else ()):
        value = getattr(task, name)
        indices = value if isinstance(value, tuple) else (value,)
        if any(not 0 <= int(i) < nx for i in indices):
            raise TaskError(f'{name} must index the state (0..{nx - 1}), got {value!r}')
    if task.state_names and len(task.state_names) != nx:
        raise TaskError(f'state_names must name the {nx} states, got {len(task.state_names)}')
    if len(task.locked_positions) != len(task.locked_joints) \
            or not np.all(np.isfinite(np.asarray(task.locked_positions, dtype=float))):
        raise TaskError(f'locked_positions must be {len(task.locked_joints)} finite numbers, '
                        f'one per locked joint, got {task.locked_positions!r}')
    for name in ('joint_kinds', 'velocity_limits'):
        value = getattr(task, name)
        if value and len(value) != len(task.joint_names):
            raise TaskError(f'{name} must have one entry per joint of joint_names '
                            f'({len(task.joint_names)}), got {len(value)}')
    both = sorted(set(task.locked_joints) & set(task.joint_names))
    if both:
        raise TaskError(f'joints {both} are both planned (joint_names) and locked')
    _goal_fields(task)


def _goal_fields(task: Task) -> None:
    """The fields goals read: joint position limits, feature indices of the goal targets."""
    limits = task.position_limits
    if limits:
        bounds = np.asarray(limits, dtype=float)
        if bounds.shape != (len(task.joint_names), 2) or np.any(np.isnan(bounds)) \
                or np.any(bounds[:, 0] > bounds[:, 1]):
            raise TaskError(f'position_limits must be one (lower, upper) pair with lower <= '
                            f'upper per joint of joint_names ({len(task.joint_names)})')
    index = task.target_orientation_index
    if index is not None and not 0 <= int(index) <= task.nphi - 9:
        raise TaskError(f'target_orientation_index must leave nine entries of phi '
                        f'(0..{task.nphi - 9}), got {index!r}')
    quaternion = task.target_orientation
    if quaternion is not None and (index is None or np.shape(quaternion) != (4,) or not abs(
            float(np.linalg.norm(np.asarray(quaternion, dtype=float))) - 1.0) < 1e-9):
        raise TaskError(f'target_orientation must be a unit quaternion (x, y, z, w) of a task '
                        f'with target_orientation_index, got {quaternion!r}')
    for name, position, velocity in task.goal_joints:
        if not all(0 <= int(i) < task.nphi for i in (position, velocity)):
            raise TaskError(f'goal_joints: the indices of {name!r} must index phi '
                            f'(0..{task.nphi - 1}), got {(position, velocity)!r}')


def _evaluate(name: str, function: Any, args: tuple[np.ndarray, ...], shape: tuple[int, ...]
              ) -> None:
    """Call a task function once on a batch; its output must have ``shape`` and be finite."""
    try:
        out = np.asarray(function(*args), dtype=float)
    except Exception as error:  # noqa: BLE001 - a user function may raise anything
        raise TaskError(f'{name} raised {type(error).__name__}: {error}') from None
    if out.shape != shape:
        raise TaskError(f'{name} must return shape {shape} for a batch of {shape[0]}, '
                        f'got {out.shape}')
    if not np.all(np.isfinite(out)):
        raise TaskError(f'{name} returned non-finite values at x0 (or the input limits)')


def _functions(task: Task) -> None:
    nx, nu = task.nx, task.nu
    rng = np.random.default_rng(0)
    x = np.asarray(task.x0, dtype=float) + 1e-3 * rng.standard_normal((BATCH, nx))
    lo = np.where(np.isfinite(task.u_min), task.u_min, -1.0)
    hi = np.where(np.isfinite(task.u_max), task.u_max, 1.0)
    u = np.vstack([lo, hi, 0.5 * (lo + hi), np.zeros(nu), lo + 0.25 * (hi - lo)])
    _evaluate('dynamics', task.dynamics, (x, u), (BATCH, nx))
    _evaluate('phi', task.phi, (x,), (BATCH, task.nphi))
    _evaluate('phi_T', task.phi_T, (x,), (BATCH, task.nzT))


def validate_task(task: Any, evaluate: bool = True) -> None:
    """Raise :class:`TaskError` naming the first malformed field of ``task``.

    ``evaluate``: also run the dynamics and features once on a batch about ``x0``.
    """
    if not isinstance(task, Task):
        raise TaskError(f'expected an i2c_ros.tasks.Task, got {type(task).__name__}')
    _fields(task)
    if evaluate:
        _functions(task)
