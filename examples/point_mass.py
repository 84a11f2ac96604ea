"""A user's own system for i2c_ros: a planar point mass with quadratic air drag.

State ``[x, y, vx, vy]`` (m, m/s), inputs ``[fx, fy]`` (N, limited to ``u_max``), mass
``m``; ``a = (f - c |v| v) / m``, semi-implicit Euler at ``dt``. The cost drives the mass
from rest at the origin to rest at ``goal``: features ``phi(x) = x`` with weights on the
position error and the velocity, and a terminal weight. The drag makes the dynamics
nonlinear, so the approximate inference matters.

Written as a user would: the dynamics and features are numba functions of the contract in
:mod:`i2c_ros.tasks.model` (``f(p, x, u, out)``, ``phi(p, x, out)``, parameters in ``p``,
nothing captured that changes), and :func:`make_task` is the factory that
``-p task:=point_mass:make_task`` (with this folder on ``PYTHONPATH``) or
``i2c-ros solve --task point_mass:make_task --task-args '{goal: [1.0, 0.5]}'`` calls.
"""
from __future__ import annotations

import math
from collections.abc import Sequence

import numba
import numpy as np

from i2c_ros.tasks import Task
from i2c_ros.tasks.model import CompiledModel, batch_dynamics, batch_features


@numba.njit(cache=True, nogil=True)
def step(p, x, u, out):
    """One step; ``p = [dt, mass, drag, u_max]``."""
    dt, mass, drag, u_max = p[0], p[1], p[2], p[3]
    for b in range(x.shape[0]):
        vx, vy = x[b, 2], x[b, 3]
        speed = math.sqrt(vx * vx + vy * vy)
        fx = min(max(u[b, 0], -u_max), u_max)
        fy = min(max(u[b, 1], -u_max), u_max)
        vx_new = vx + dt * (fx - drag * speed * vx) / mass
        vy_new = vy + dt * (fy - drag * speed * vy) / mass
        out[b, 0] = x[b, 0] + dt * vx_new
        out[b, 1] = x[b, 1] + dt * vy_new
        out[b, 2] = vx_new
        out[b, 3] = vy_new


@numba.njit(cache=True, nogil=True)
def state_features(p, x, out):
    """``phi(x) = x``."""
    for b in range(x.shape[0]):
        for i in range(4):
            out[b, i] = x[b, i]


def make_task(horizon: int = 60, dt: float = 0.05, mass: float = 1.0, drag: float = 0.5,
              u_max: float = 1.0, goal: Sequence[float] = (1.0, 1.0),
              process_noise: float = 1e-5, seed: int = 0) -> Task:
    """The point-mass task (module docstring); ``goal`` is the target position in m."""
    model = CompiledModel(step, state_features, state_features,
                          np.array([dt, mass, drag, u_max]))
    phi = batch_features(model, 4)
    target = np.array([goal[0], goal[1], 0.0, 0.0])
    rng = np.random.default_rng(seed)
    return Task(
        name='point_mass', nx=4, nu=2, dt=dt, horizon=horizon,
        x0=np.zeros(4), x0_cov=1e-6 * np.eye(4), process_noise=process_noise * np.eye(4),
        u_min=-u_max * np.ones(2), u_max=u_max * np.ones(2),
        dynamics=batch_dynamics(model, 4), phi=phi, phi_T=phi,
        z_target=np.concatenate([target, np.zeros(2)]), zT_target=target,
        Q=np.diag([10.0, 10.0, 1.0, 1.0]), R=0.1 * np.eye(2),
        Qf=np.diag([100.0, 100.0, 10.0, 10.0]),
        input_prior_mean=1e-3 * rng.standard_normal((horizon, 2)),
        input_prior_cov=np.eye(2), alpha0=0.1,
        state_names=('x', 'y', 'x_dot', 'y_dot'), joint_names=('x', 'y'),
        actuated_joints=('x', 'y'), compiled=model)
