"""A compiled model from outside the package runs the compiled E-step without solver edits.

The model contract of ``i2c_ros.tasks.model``: numba functions ``dynamics(p, x, u, out)``,
``features(p, x, out)``, ``terminal_features(p, x, out)``. Here a damped pendulum with a
drag term and its own feature map, written only in this file.
"""
import math
from dataclasses import replace

import numba
import numpy as np
import pytest

from i2c_ros import I2C, tasks
from i2c_ros.solver import em
from i2c_ros.tasks.model import CompiledModel, batch_dynamics, batch_features


@numba.njit(nogil=True)
def drag_pendulum_step(p, x, u, out):
    dt, drag, lo, hi = p[0], p[1], p[2], p[3]
    for b in range(x.shape[0]):
        uc = min(max(u[b, 0], lo), hi)
        thdd = 9.81 * math.sin(x[b, 0]) - drag * x[b, 1] * abs(x[b, 1]) + 3.0 * uc
        thd = x[b, 1] + dt * thdd
        out[b, 0] = x[b, 0] + dt * thd
        out[b, 1] = thd


@numba.njit(nogil=True)
def drag_pendulum_features(p, x, out):
    for b in range(x.shape[0]):
        out[b, 0] = 1.0 - math.cos(x[b, 0])
        out[b, 1] = x[b, 1]


@numba.njit(nogil=True)
def drag_pendulum_terminal(p, x, out):
    for b in range(x.shape[0]):
        out[b, 0] = 1.0 - math.cos(x[b, 0])


def _task(horizon=40):
    model = CompiledModel(drag_pendulum_step, drag_pendulum_features, drag_pendulum_terminal,
                          np.array([0.05, 0.2, -2.0, 2.0]))
    base = tasks.pendulum(horizon=horizon)
    return replace(base, name='drag_pendulum', x0=np.array([np.pi - 0.3, 0.0]),
                   dynamics=batch_dynamics(model, 2), phi=batch_features(model, 2),
                   phi_T=batch_features(model, 1, terminal=True),
                   z_target=np.zeros(3), zT_target=np.zeros(1),
                   Q=np.diag([10.0, 0.1]), R=np.array([[1.0]]), Qf=np.array([[50.0]]),
                   compiled=model)


def test_a_user_model_runs_compiled_and_equals_the_plain_path():
    task = _task()
    fast = I2C(task, inference='cubature', mode='expert')
    assert fast.compiled
    slow = I2C(replace(task, compiled=None), inference='cubature', mode='expert')
    a, b = fast.solve(iterations=8), slow.solve(iterations=8)
    np.testing.assert_allclose(a.expected_cost_history, b.expected_cost_history, rtol=1e-9)
    np.testing.assert_allclose(a.joint_mean, b.joint_mean, rtol=1e-9, atol=1e-12)
    assert a.expected_cost_history[-1] < a.expected_cost_history[0]


def test_models_share_one_compiled_e_step():
    I2C(tasks.pendulum(horizon=40), inference='cubature').solve(iterations=2)
    before = list(em.em_compiled.dispatcher.signatures)
    I2C(_task(), inference='cubature').solve(iterations=2)
    assert list(em.em_compiled.dispatcher.signatures) == before


def test_terminal_features_are_the_models_own():
    task = _task()
    x = np.array([[0.5, 1.0], [1.0, -2.0]])
    np.testing.assert_allclose(task.phi_T(x)[:, 0], 1.0 - np.cos(x[:, 0]))
    np.testing.assert_allclose(task.phi(x), np.stack([1.0 - np.cos(x[:, 0]), x[:, 1]], 1))
    with pytest.raises(ValueError, match='broadcast'):
        task.dynamics(np.zeros((3, 2)), np.zeros((2, 1)))
