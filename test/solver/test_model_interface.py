"""A compiled model from outside the package runs the compiled E-step without solver edits.

The model contract of ``i2c_ros.tasks.model``: numba functions ``dynamics(p, x, u, out)``,
``features(p, x, out)``, ``terminal_features(p, x, out)`` and, optionally, the exact
Jacobians for the linearisation. Here a damped pendulum with a drag term and its own
feature map, written only in this file.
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


@numba.njit(nogil=True)
def drag_pendulum_jacobian(p, z, y, J):
    dt, drag, lo, hi = p[0], p[1], p[2], p[3]
    uc = min(max(z[2], lo), hi)
    inside = 1.0 if lo < z[2] < hi else 0.0
    thd = z[1] + dt * (9.81 * math.sin(z[0]) - drag * z[1] * abs(z[1]) + 3.0 * uc)
    y[0] = z[0] + dt * thd
    y[1] = thd
    J[1, 0] = dt * 9.81 * math.cos(z[0])
    J[1, 1] = 1.0 - dt * drag * 2.0 * abs(z[1])
    J[1, 2] = dt * 3.0 * inside
    J[0, 0] = 1.0 + dt * J[1, 0]
    J[0, 1] = dt * J[1, 1]
    J[0, 2] = dt * J[1, 2]


@numba.njit(nogil=True)
def drag_pendulum_features_jacobian(p, x, y, J):
    y[0] = 1.0 - math.cos(x[0])
    y[1] = x[1]
    J[0, 0] = math.sin(x[0])
    J[0, 1] = 0.0
    J[1, 0] = 0.0
    J[1, 1] = 1.0


def test_a_user_models_jacobians_replace_the_stencil_of_the_linearisation():
    task = _task()
    c = task.compiled
    exact = replace(task, compiled=CompiledModel(
        c.dynamics, c.features, c.terminal_features, c.params, drag_pendulum_jacobian,
        drag_pendulum_features_jacobian))
    assert exact.compiled.jacobians and not c.jacobians
    a = I2C(exact, inference='linearize', mode='expert').solve(iterations=8)
    b = I2C(task, inference='linearize', mode='expert').solve(iterations=8)
    np.testing.assert_allclose(a.joint_mean, b.joint_mean, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(a.joint_cov, b.joint_cov, rtol=1e-6, atol=1e-10)
    assert not np.array_equal(a.joint_mean, b.joint_mean)
    cub = I2C(exact, inference='cubature', mode='expert').solve(iterations=3)
    ref = I2C(task, inference='cubature', mode='expert').solve(iterations=3)
    np.testing.assert_array_equal(cub.joint_mean, ref.joint_mean)
    with pytest.raises(ValueError, match='both'):
        CompiledModel(c.dynamics, c.features, c.terminal_features, c.params,
                      drag_pendulum_jacobian)
