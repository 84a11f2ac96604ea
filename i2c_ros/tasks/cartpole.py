"""Cartpole swing-up (method section 7).

Written once, as the compiled functions of the :mod:`~i2c_ros.tasks.model` contract;
the task's numpy functions are derived from them. The sine and cosine of the pole angle
are reused while consecutive points share it (as in :mod:`~i2c_ros.tasks.pendulum`).
"""
from __future__ import annotations

import math

import numpy as np

from i2c_ros.numerics.jit import leaf
from i2c_ros.tasks.model import CompiledModel, batch_dynamics, batch_features
from i2c_ros.tasks.task import Task


def cartpole_params(dt: float = 0.004, u_max: float = 5.0) -> np.ndarray:
    """``[dt, g, cart mass, pole mass, pole length, u_min, u_max]``."""
    return np.array([dt, 9.81, 0.37, 0.127, 0.3365, -u_max, u_max])


@leaf
def cartpole_step(p: np.ndarray, x: np.ndarray, u: np.ndarray, out: np.ndarray) -> None:
    """Explicit Euler step of state ``[x, th, xd, thd]``, ``u`` clipped to its limits."""
    dt, g, mc, mp, length, lo, hi = p[0], p[1], p[2], p[3], p[4], p[5], p[6]
    mt = mc + mp
    last, s, c = math.nan, 0.0, 0.0
    for b in range(x.shape[0]):
        th, xd, thd = x[b, 1], x[b, 2], x[b, 3]
        uc = min(max(u[b, 0], lo), hi)
        if th != last:
            last = th
            s, c = math.sin(th), math.cos(th)
        thdd = (-mp * length * s * c * thd * thd + mt * g * s - uc * c) / (
            length * (4.0 / 3.0 * mt - mp * c * c))
        xdd = (mp * length * s * thd * thd - mp * length * thdd * c + uc) / mt
        out[b, 0] = x[b, 0] + dt * xd
        out[b, 1] = th + dt * thd
        out[b, 2] = xd + dt * xdd
        out[b, 3] = thd + dt * thdd


@leaf
def cartpole_features(p: np.ndarray, x: np.ndarray, out: np.ndarray) -> None:
    """Features ``[x, sin th, cos th, xd, thd]`` (running and terminal)."""
    last, s, c = math.nan, 0.0, 0.0
    for b in range(x.shape[0]):
        if x[b, 1] != last:
            last = x[b, 1]
            s, c = math.sin(last), math.cos(last)
        out[b, 0] = x[b, 0]
        out[b, 1] = s
        out[b, 2] = c
        out[b, 3] = x[b, 2]
        out[b, 4] = x[b, 3]


def cartpole_model(dt: float = 0.004) -> CompiledModel:
    """The compiled cartpole of method section 7 at time step ``dt``."""
    return CompiledModel(cartpole_step, cartpole_features, cartpole_features,
                         cartpole_params(dt=dt))


def cartpole(horizon: int = 500, process_noise: float = 1e-6, seed: int = 0,
             dt: float = 0.004) -> Task:
    """Cartpole swing-up with the numbers of method section 7.

    The default plant noise is the evaluation protocol's ``1e-6 I`` (method section 8).
    A joints goal (:mod:`i2c_ros.planner.goals`) may set the cart's position and velocity
    (features 0 and 3); the pole stays the swing-up's.
    """
    model = cartpole_model(dt)
    phi = batch_features(model, 5)
    rng = np.random.default_rng(seed)
    weights = np.diag([1.0, 1.0, 100.0, 10.0, 1.0])
    return Task(
        name='cartpole', nx=4, nu=1, dt=dt, horizon=horizon,
        x0=np.array([0.0, np.pi, 0.0, 0.0]), x0_cov=1e-5 * np.eye(4),
        process_noise=process_noise * np.eye(4),
        u_min=np.array([-5.0]), u_max=np.array([5.0]),
        dynamics=batch_dynamics(model, 4), phi=phi, phi_T=phi,
        z_target=np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0]),
        zT_target=np.array([0.0, 0.0, 1.0, 0.0, 0.0]),
        Q=weights, R=np.array([[1.0]]), Qf=weights.copy(),
        input_prior_mean=1e-3 * rng.standard_normal((horizon, 1)),
        input_prior_cov=np.array([[1.0]]), alpha0=1.0 / 80.0,
        state_names=('x', 'theta', 'x_dot', 'theta_dot'), joint_names=('cart', 'pole'),
        actuated_joints=('cart',), angle_indices=(1,), upright_index=1,
        goal_joints=(('cart', 0, 3),), compiled=model,
    )
