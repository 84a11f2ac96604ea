"""The chance margins in the receding horizon: from each replan's posterior, for the next."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import norm

from i2c_ros import I2C, tasks
from i2c_ros.planner.chance import tightened_for
from i2c_ros.planner.receding_horizon import RecedingHorizon
from i2c_ros.solver.options import PlannerOptions


@pytest.fixture(scope='module')
def limited() -> tasks.Task:
    return tasks.make('ur5_reach_limited', {'horizon': 30})


def test_the_margins_are_z_p_times_the_largest_posterior_sigma(limited):
    sol = I2C(limited, inference='linearize').solve(iterations=5)
    tight = tightened_for(limited, sol)
    assert tight is not None
    std = np.sqrt(np.diagonal(sol.state_cov, axis1=1, axis2=2))
    n = len(limited.joint_names)
    expected = norm.ppf(0.95) * std.max(axis=0)
    np.testing.assert_allclose(tight.joint_limits.chance_position, expected[:n], rtol=1e-9)
    np.testing.assert_allclose(tight.joint_limits.chance_velocity, expected[n:], rtol=1e-9)
    assert tightened_for(tight, sol) is None  # the same margins: nothing to rebuild


def test_a_task_without_a_confidence_is_left_alone(limited):
    plain = tasks.make('ur5_reach', {'horizon': 30})
    sol = I2C(plain, inference='linearize').solve(iterations=2)
    assert tightened_for(plain, sol) is None
    loose = tasks.make('ur5_reach_limited', {'horizon': 30, 'limit_confidence': None})
    assert tightened_for(loose, I2C(loose, inference='linearize').solve(iterations=2)) is None


def test_each_replan_sets_the_margins_of_the_next(limited):
    planner = RecedingHorizon(limited, PlannerOptions.from_mapping(
        {'inference': 'linearize', 'warmup_iterations': 5, 'iterations_per_replan': 2}))
    assert not np.any(planner.task.joint_limits.chance_position)
    result = planner.warm_up()
    margins = planner.task.joint_limits.chance_position
    assert np.all(margins > 0)
    assert not np.any(result.solver.task.joint_limits.chance_position)  # planned without
    planner.adopt_origin(0)
    result = planner.replan(limited.x0, 10**8)
    assert result.solver.task.joint_limits.chance_position is margins  # planned with them
