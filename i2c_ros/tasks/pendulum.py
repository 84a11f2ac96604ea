"""Pendulum swing-up (method page section 7)."""
from __future__ import annotations

import numpy as np

from i2c_ros.tasks import compiled
from i2c_ros.tasks.task import CompiledModel, Task

GRAVITY = 9.80665


def pendulum_params(dt: float = 0.05, mass: float = 1.0, length: float = 1.0,
                    damping: float = 0.01, u_max: float = 2.0) -> np.ndarray:
    """Parameter vector shared by the numpy and compiled dynamics."""
    return np.array([dt, mass, length, damping, GRAVITY, -u_max, u_max])


def pendulum_dynamics(params: np.ndarray):
    """Vectorised semi-implicit Euler step, ``theta = 0`` upright, ``u`` clipped."""
    dt, m, length, d, g, u_lo, u_hi = params

    def step(x: np.ndarray, u: np.ndarray) -> np.ndarray:
        th, thd = x[..., 0], x[..., 1]
        uc = np.clip(u[..., 0], u_lo, u_hi)
        thdd = -(3.0 * g / (2.0 * length)) * np.sin(th + np.pi) - d * thd \
            + 3.0 * uc / (m * length ** 2)
        thd_new = thd + dt * thdd
        return np.stack([th + dt * thd_new, thd_new], axis=-1)

    return step


def pendulum_phi(x: np.ndarray) -> np.ndarray:
    """Features ``[sin th, cos th, thd]``."""
    return np.stack([np.sin(x[..., 0]), np.cos(x[..., 0]), x[..., 1]], axis=-1)


def pendulum(horizon: int = 100, process_noise: float = 1e-3, R: float = 2.0,
             seed: int = 0, dt: float = 0.05) -> Task:
    """Pendulum swing-up with the numbers of method page section 7.

    The default plant noise is the evaluation protocol's ``1e-3 I`` (method section 8).
    """
    params = pendulum_params(dt=dt)
    rng = np.random.default_rng(seed)
    return Task(
        name='pendulum', nx=2, nu=1, dt=dt, horizon=horizon,
        x0=np.array([np.pi, 0.0]), x0_cov=1e-5 * np.eye(2),
        process_noise=process_noise * np.eye(2),
        u_min=np.array([-2.0]), u_max=np.array([2.0]),
        dynamics=pendulum_dynamics(params), phi=pendulum_phi, phi_T=pendulum_phi,
        z_target=np.array([0.0, 1.0, 0.0, 0.0]), zT_target=np.array([0.0, 1.0, 0.0]),
        Q=np.diag([1.0, 100.0, 1.0]), R=np.array([[R]]), Qf=np.diag([1.0, 100.0, 1.0]),
        input_prior_mean=1e-2 * rng.standard_normal((horizon, 1)),
        input_prior_cov=np.array([[2.0]]), alpha0=0.01,
        state_names=('theta', 'theta_dot'), joint_names=('pendulum',),
        actuated_joints=('pendulum',), angle_indices=(0,), upright_index=0,
        compiled=CompiledModel(compiled.PENDULUM, params),
    )
