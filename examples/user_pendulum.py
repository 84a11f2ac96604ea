"""The built-in pendulum written as a user would write it: a module outside i2c_ros.

Used by ``i2c-ros bench`` (``user_task_compiled_ms_per_iter`` and
``user_task_numpy_ms_per_iter``) to show what a user's own model costs against the
built-in one. Run it as ``i2c-ros solve --task user_pendulum:make_task`` with this folder
on ``PYTHONPATH``; ``--task-args '{compiled: false}'`` gives the plain numpy version.
"""
from __future__ import annotations

import math

import numba
import numpy as np

from i2c_ros.tasks import Task, pendulum
from i2c_ros.tasks.model import CompiledModel, batch_dynamics, batch_features

PARAMS = np.array([0.05, 1.0, 1.0, 0.01, 9.80665, -2.0, 2.0])


@numba.njit(cache=True, nogil=True)
def step(p, x, u, out):
    """Semi-implicit Euler, theta = 0 upright: p = [dt, m, l, damping, g, u_min, u_max]."""
    dt, m, length, d, g, lo, hi = p[0], p[1], p[2], p[3], p[4], p[5], p[6]
    for b in range(x.shape[0]):
        uc = min(max(u[b, 0], lo), hi)
        thdd = (-(3.0 * g / (2.0 * length)) * math.sin(x[b, 0] + math.pi) - d * x[b, 1]
                + 3.0 * uc / (m * length * length))
        thd = x[b, 1] + dt * thdd
        out[b, 0] = x[b, 0] + dt * thd
        out[b, 1] = thd


@numba.njit(cache=True, nogil=True)
def features(p, x, out):
    """[sin theta, cos theta, theta_dot]."""
    for b in range(x.shape[0]):
        out[b, 0] = math.sin(x[b, 0])
        out[b, 1] = math.cos(x[b, 0])
        out[b, 2] = x[b, 1]


def numpy_step(x, u):
    """The same step in numpy (the plain path)."""
    dt, m, length, d, g, lo, hi = PARAMS
    uc = np.clip(u[..., 0], lo, hi)
    thdd = -(3.0 * g / (2.0 * length)) * np.sin(x[..., 0] + np.pi) - d * x[..., 1] \
        + 3.0 * uc / (m * length * length)
    thd = x[..., 1] + dt * thdd
    return np.stack([x[..., 0] + dt * thd, thd], axis=-1)


def numpy_features(x):
    """The same features in numpy."""
    return np.stack([np.sin(x[..., 0]), np.cos(x[..., 0]), x[..., 1]], axis=-1)


def make_task(horizon: int = 100, compiled: bool = True, seed: int = 0) -> Task:
    """The pendulum swing-up, its model compiled from this module (or plain numpy)."""
    base = pendulum(horizon=horizon, seed=seed)
    if not compiled:
        return base.with_options(name='user_pendulum', dynamics=numpy_step, phi=numpy_features,
                                 phi_T=numpy_features, compiled=None)
    model = CompiledModel(step, features, features, PARAMS)
    phi = batch_features(model, 3)
    return base.with_options(name='user_pendulum', dynamics=batch_dynamics(model, 2), phi=phi,
                             phi_T=phi, compiled=model)
