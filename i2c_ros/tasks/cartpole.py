"""Cartpole swing-up (method page section 7)."""
from __future__ import annotations

import numpy as np

from i2c_ros.tasks import compiled
from i2c_ros.tasks.task import CompiledModel, Task


def cartpole_params(dt: float = 0.004, u_max: float = 5.0) -> np.ndarray:
    """``[dt, g, cart mass, pole mass, pole length, u_min, u_max]``."""
    return np.array([dt, 9.81, 0.37, 0.127, 0.3365, -u_max, u_max])


def cartpole_dynamics(params: np.ndarray):
    """Vectorised explicit Euler step of state ``[x, th, xd, thd]``, ``u`` clipped."""
    dt, g, mc, mp, length, u_lo, u_hi = params
    mt = mc + mp

    def step(x: np.ndarray, u: np.ndarray) -> np.ndarray:
        th, xd, thd = x[..., 1], x[..., 2], x[..., 3]
        uc = np.clip(u[..., 0], u_lo, u_hi)
        s, c = np.sin(th), np.cos(th)
        thdd = (-mp * length * s * c * thd ** 2 + mt * g * s - uc * c) / (
            length * (4.0 / 3.0 * mt - mp * c ** 2))
        xdd = (mp * length * s * thd ** 2 - mp * length * thdd * c + uc) / mt
        return np.stack([x[..., 0] + dt * xd, th + dt * thd, xd + dt * xdd,
                         thd + dt * thdd], axis=-1)

    return step


def cartpole_phi(x: np.ndarray) -> np.ndarray:
    """Features ``[x, sin th, cos th, xd, thd]``."""
    return np.stack([x[..., 0], np.sin(x[..., 1]), np.cos(x[..., 1]), x[..., 2], x[..., 3]],
                    axis=-1)


def cartpole(horizon: int = 500, process_noise: float = 1e-6, seed: int = 0,
             dt: float = 0.004) -> Task:
    """Cartpole swing-up with the numbers of method page section 7.

    The default plant noise is the evaluation protocol's ``1e-6 I`` (method section 8).
    """
    params = cartpole_params(dt=dt)
    rng = np.random.default_rng(seed)
    weights = np.diag([1.0, 1.0, 100.0, 10.0, 1.0])
    return Task(
        name='cartpole', nx=4, nu=1, dt=dt, horizon=horizon,
        x0=np.array([0.0, np.pi, 0.0, 0.0]), x0_cov=1e-5 * np.eye(4),
        process_noise=process_noise * np.eye(4),
        u_min=np.array([-5.0]), u_max=np.array([5.0]),
        dynamics=cartpole_dynamics(params), phi=cartpole_phi, phi_T=cartpole_phi,
        z_target=np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0]),
        zT_target=np.array([0.0, 0.0, 1.0, 0.0, 0.0]),
        Q=weights, R=np.array([[1.0]]), Qf=weights.copy(),
        input_prior_mean=1e-3 * rng.standard_normal((horizon, 1)),
        input_prior_cov=np.array([[1.0]]), alpha0=1.0 / 80.0,
        state_names=('x', 'theta', 'x_dot', 'theta_dot'), joint_names=('cart', 'pole'),
        actuated_joints=('cart',), angle_indices=(1,), upright_index=1,
        compiled=CompiledModel(compiled.CARTPOLE, params),
    )
