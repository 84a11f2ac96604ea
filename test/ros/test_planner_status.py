"""The replan figures of the planner status (ROS-free: the values before they are sent)."""
from __future__ import annotations

import math

import pytest

from i2c_ros import tasks
from i2c_ros.planner.receding_horizon import RecedingHorizon, violation_max
from i2c_ros.ros.latency import LatencyHistogram
from i2c_ros.ros.planner_status import replan_values
from i2c_ros.wire import names


def _values(planner: RecedingHorizon) -> dict[str, object]:
    result = planner.warm_up()
    solve = LatencyHistogram()
    solve.add(result.solve_ms)
    return replan_values(planner.task.name, result, solve)


def test_the_status_has_no_planned_violation_without_joint_limits_or_a_plan():
    values = _values(RecedingHorizon(tasks.pendulum(horizon=20), {'warmup_iterations': 5}))
    assert values[names.PLANNED_VIOLATION_MAX] == 0.0
    assert set(values) >= {names.ALPHA, names.EXPECTED_COST, names.SOLVE_MS}
    assert math.isnan(replan_values('pendulum', None, LatencyHistogram())[
        names.PLANNED_VIOLATION_MAX])
    assert names.PLANNED_VIOLATION_MAX in names.PLANNER_KEYS


def test_the_status_carries_the_newest_plans_planned_violation():
    pytest.importorskip('pinocchio')
    pytest.importorskip('example_robot_data')
    planner = RecedingHorizon(tasks.make('ur5_reach_limited'),
                              {'horizon': 20, 'warmup_iterations': 10})
    values = _values(planner)
    expected = violation_max(planner.solver, planner.plan.solution)
    assert values[names.PLANNED_VIOLATION_MAX] == expected and 0.05 < expected <= 1.0
