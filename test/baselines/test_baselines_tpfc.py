"""T-PFC: transcription constraints, bounds, linear tasks and untranscribable tasks."""
from dataclasses import replace

import numpy as np
import pytest

from i2c_ros import tasks
from i2c_ros.baselines import tpfc
from i2c_ros.baselines.derivatives import rollout
from i2c_ros.baselines.lqr import deterministic_cost, policy_rollout
from i2c_ros.baselines.tpfc import symbolic_model


@pytest.fixture(scope='module')
def short_pendulum():
    task = tasks.pendulum(horizon=40, dt=0.1)
    return task, tpfc(task)


def test_tpfc_solution_satisfies_dynamics_and_bounds(short_pendulum):
    task, res = short_pendulum
    assert res.converged and res.info['return_status'] == 'Solve_Succeeded'
    H, nx, nu = task.horizon, task.nx, task.nu
    assert res.xs.shape == (H + 1, nx) and res.us.shape == (H, nu)
    np.testing.assert_allclose(res.xs[0], task.x0, atol=1e-10)
    np.testing.assert_allclose(rollout(task, res.us), res.xs, atol=1e-6)
    assert np.all(res.us <= task.u_max) and np.all(res.us >= task.u_min)
    assert np.abs(res.us).max() > 2.0 - 1e-6  # the bound is active
    assert res.cost == pytest.approx(task.cost(res.xs, res.us))
    assert res.cost < task.cost(rollout(task, task.clip(task.input_prior_mean)),
                                task.clip(task.input_prior_mean))


def test_tpfc_policy_tracks_its_optimum(short_pendulum):
    task, res = short_pendulum
    cost, xs, _ = deterministic_cost(task, res.policy)
    np.testing.assert_allclose(xs, res.xs, atol=1e-5)
    assert cost == pytest.approx(res.cost, rel=1e-6)
    # the LQR feedback corrects a perturbed start better than the open loop
    x0 = task.x0 + np.array([0.05, -0.1])
    closed, _ = policy_rollout(task, res.policy, x0)
    opened = rollout(task, res.us, x0)
    assert np.abs(closed[0, -1] - res.xs[-1]).max() < np.abs(opened[-1] - res.xs[-1]).max()


def test_tpfc_linear_task_matches_riccati_cost():
    A = np.array([[1.0, 0.1], [-0.05, 1.0]])
    B = np.array([[0.0], [0.1]])
    task = tasks.linear_quadratic(A, B, np.eye(2), 0.2, 5 * np.eye(2), 30, [1.0, 1.0])
    P = 5 * np.eye(2)
    for _ in range(30):
        L = np.linalg.solve(0.2 + B.T @ P @ B, B.T @ P @ A)
        P = np.eye(2) + A.T @ P @ (A - B @ L)
    res = tpfc(task)
    assert res.cost == pytest.approx(task.x0 @ P @ task.x0, rel=1e-7)


def test_tpfc_linear_bounded_inputs():
    task = tasks.linear_quadratic([[1.0, 0.1], [0.0, 1.0]], [[0.0], [0.1]], np.eye(2), 0.01,
                                  10 * np.eye(2), 20, [3.0, 0.0], u_min=-1.0, u_max=1.0)
    res = tpfc(task)
    assert res.converged
    assert np.all(np.abs(res.us) <= 1.0) and np.isclose(np.abs(res.us).max(), 1.0)


def test_untranscribable_tasks_raise_value_error():
    base = tasks.pendulum(horizon=10)
    with pytest.raises(ValueError, match="cannot transcribe task 'mystery'.*symbolic"):
        tpfc(replace(base, name='mystery', compiled=None))

    def other_dynamics(x, u):
        return x + 0.1 * np.tanh(u)

    with pytest.raises(ValueError, match='dynamics differs from the symbolic model'):
        symbolic_model(replace(base, dynamics=other_dynamics))
