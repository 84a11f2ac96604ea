"""Swing-ups of the built-in tasks (method section 7)."""
import numpy as np
import pytest

from i2c_ros import I2C, tasks
from i2c_ros.evaluation.rollouts import rollout

pytestmark = pytest.mark.slow


def test_pendulum_swings_up():
    task = tasks.pendulum()
    sol = I2C(task, inference='cubature', mode='expert',
              certainty_equivalent=True).solve(iterations=200)
    assert np.cos(sol.state_mean[-1, 0]) > 0.99
    clean = rollout(task, sol.policy.gated(False), n=1, process_noise=np.zeros((2, 2)))
    assert np.cos(clean.states[0, -1, 0]) > 0.99
    assert sol.expected_cost_history[-1] < 0.5 * sol.expected_cost_history[0]


def test_cartpole_swings_up():
    task = tasks.cartpole()
    sol = I2C(task, inference='cubature', mode='expert').solve(iterations=100)
    assert np.cos(sol.state_mean[-1, 1]) > 0.99
    clean = rollout(task, sol.policy.gated(False), n=1, process_noise=np.zeros((4, 4)))
    assert np.cos(clean.states[0, -1, 1]) > 0.99
