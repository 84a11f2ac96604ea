"""Pendulum swing-up (method section 7).

The model is written once, as the compiled functions of the
:mod:`~i2c_ros.tasks.model` contract; the task's numpy functions are derived from them.
The sine of the angle is reused while consecutive points share it: the sigma points along
the Cholesky directions after the angle's (and most of the linearisation stencil) leave
the angle unchanged, so about half the evaluations repeat.
"""
from __future__ import annotations

import math

import numpy as np

from i2c_ros.numerics.jit import leaf
from i2c_ros.tasks.model import CompiledModel, batch_dynamics, batch_features
from i2c_ros.tasks.task import Task

GRAVITY = 9.80665


def pendulum_params(dt: float = 0.05, mass: float = 1.0, length: float = 1.0,
                    damping: float = 0.01, u_max: float = 2.0) -> np.ndarray:
    """``[dt, mass, length, damping, g, u_min, u_max]``."""
    return np.array([dt, mass, length, damping, GRAVITY, -u_max, u_max])


@leaf
def pendulum_step(p: np.ndarray, x: np.ndarray, u: np.ndarray, out: np.ndarray) -> None:
    """Semi-implicit Euler step, ``theta = 0`` upright, ``u`` clipped to its limits."""
    dt, m, length, d, g, lo, hi = p[0], p[1], p[2], p[3], p[4], p[5], p[6]
    last, s = math.nan, 0.0
    for b in range(x.shape[0]):
        if x[b, 0] != last:
            last = x[b, 0]
            s = math.sin(last + math.pi)
        uc = min(max(u[b, 0], lo), hi)
        thdd = -(3.0 * g / (2.0 * length)) * s - d * x[b, 1] + 3.0 * uc / (m * length * length)
        thd = x[b, 1] + dt * thdd
        out[b, 0] = x[b, 0] + dt * thd
        out[b, 1] = thd


@leaf
def pendulum_features(p: np.ndarray, x: np.ndarray, out: np.ndarray) -> None:
    """Features ``[sin th, cos th, thd]`` (running and terminal)."""
    last, s, c = math.nan, 0.0, 0.0
    for b in range(x.shape[0]):
        if x[b, 0] != last:
            last = x[b, 0]
            s, c = math.sin(last), math.cos(last)
        out[b, 0] = s
        out[b, 1] = c
        out[b, 2] = x[b, 1]


def pendulum_model(dt: float = 0.05) -> CompiledModel:
    """The compiled pendulum of method section 7 at time step ``dt``."""
    return CompiledModel(pendulum_step, pendulum_features, pendulum_features,
                         pendulum_params(dt=dt))


def pendulum(horizon: int = 100, process_noise: float = 1e-3, R: float = 2.0,
             seed: int = 0, dt: float = 0.05) -> Task:
    """Pendulum swing-up with the numbers of method section 7.

    The default plant noise is the evaluation protocol's ``1e-3 I`` (method section 8).
    """
    model = pendulum_model(dt)
    phi = batch_features(model, 3)
    rng = np.random.default_rng(seed)
    return Task(
        name='pendulum', nx=2, nu=1, dt=dt, horizon=horizon,
        x0=np.array([np.pi, 0.0]), x0_cov=1e-5 * np.eye(2),
        process_noise=process_noise * np.eye(2),
        u_min=np.array([-2.0]), u_max=np.array([2.0]),
        dynamics=batch_dynamics(model, 2), phi=phi, phi_T=phi,
        z_target=np.array([0.0, 1.0, 0.0, 0.0]), zT_target=np.array([0.0, 1.0, 0.0]),
        Q=np.diag([1.0, 100.0, 1.0]), R=np.array([[R]]), Qf=np.diag([1.0, 100.0, 1.0]),
        input_prior_mean=1e-2 * rng.standard_normal((horizon, 1)),
        input_prior_cov=np.array([[2.0]]), alpha0=0.01,
        state_names=('theta', 'theta_dot'), joint_names=('pendulum',),
        actuated_joints=('pendulum',), angle_indices=(0,), upright_index=0,
        compiled=model,
    )
