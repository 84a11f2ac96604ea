"""The task-dependent planner parameters: cost weights, start outputs, effort offset (no node)."""
from __future__ import annotations

import numpy as np
import pytest

from i2c_ros import tasks
from i2c_ros.planner.receding_horizon import RecedingHorizon
from i2c_ros.planner.start import gravity_output, hold_output
from i2c_ros.ros import parameter_help, parameters, task_settings
from i2c_ros.tasks.robots.kinematics import gravity_torque

DEFAULTS = {spec.name: spec.default for spec in parameters.PLANNER}


@pytest.fixture(scope='module')
def ur5() -> tasks.Task:
    return tasks.make('ur5_reach')


def test_minus_one_stands_for_the_task_weight_and_other_negatives_are_refused():
    assert parameters.validate({'position_weight': -1.0}) is None
    assert 'must be >= 0' in parameters.validate({'torque_weight': -0.5})
    assert 'must be in' in parameters.validate({'terminal_scale': -2.0})
    assert parameters.validate({'joint_weight': 0.0}) is None
    shown = {e.name: e for e in parameter_help.planner_entries()}
    assert shown['position_weight'].default == '-1'
    assert shown['effort_offset'].choices == 'none, gravity'


def test_a_weight_goes_to_the_next_replan_and_minus_one_restores_the_task_s(ur5):
    planner = RecedingHorizon(ur5)
    assert task_settings.change_reason(ur5, planner, {'position_weight': 3.0}) is None
    assert planner.next_task().cost_weights.position_weight == 3.0
    assert planner.base_task.cost_weights.position_weight == 1e4  # until the next replan
    assert task_settings.change_reason(ur5, planner, {'position_weight': -1.0}) is None
    assert planner.next_task().cost_weights == ur5.cost_weights
    reason = task_settings.change_reason(ur5, planner, {'orientation_weight': 1.0})
    assert 'no orientation feature' in reason
    assert task_settings.given_weights(DEFAULTS) == {}


def test_a_task_without_named_weights_or_a_robot_refuses_them_in_one_line():
    pendulum = tasks.pendulum()
    planner = RecedingHorizon(pendulum)
    assert 'no named cost weights' in task_settings.change_reason(
        pendulum, planner, {'velocity_weight': 2.0})
    assert task_settings.change_reason(pendulum, planner, {'velocity_weight': -1.0}) is None
    assert 'no robot model' in task_settings.change_reason(
        pendulum, planner, {'start_output': 'gravity'})
    assert 'no robot model' in task_settings.change_reason(
        pendulum, planner, {'effort_offset': 'gravity'})
    assert task_settings.change_reason(None, None, {'velocity_weight': 2.0}) is None
    for bad, reason in (({'position_weight': 1.0}, 'no named cost weights'),
                        ({'start_output': 'gravity'}, 'no robot model'),
                        ({'effort_offset': 'gravity'}, 'no robot model')):
        with pytest.raises(ValueError, match=reason):
            task_settings.check_task(pendulum, {**DEFAULTS, **bad})
    task_settings.check_task(pendulum, {**DEFAULTS, 'start_output': 'hold'})


def test_the_start_outputs_and_the_offset_are_the_core_s(ur5):
    x = ur5.x0.copy()
    x[:6] += 0.3
    moved = x.copy()
    moved[:6] += 0.01
    start = task_settings.StartOutput(ur5)
    assert start('none', x) is None
    assert np.array_equal(start('gravity', moved), gravity_output(ur5, moved))
    held = start('hold', x)
    assert np.allclose(held, hold_output(ur5, x).act(0, x).u)
    assert np.allclose(start('hold', moved), hold_output(ur5, x).act(0, moved).u)  # x's hold
    start.reset()
    assert np.allclose(start('hold', moved), hold_output(ur5, moved).act(0, moved).u)
    assert task_settings.EffortOffset(ur5, 'none')(x) == 0.0
    assert np.array_equal(task_settings.EffortOffset(ur5, 'gravity')(x),
                          gravity_torque(ur5, x[:6]))


def test_the_first_plan_is_warm_only_inside_the_warm_up_plan_s_gate():
    pendulum = tasks.pendulum()
    planner = RecedingHorizon(pendulum, {'warmup_iterations': 40})
    planner.warm_up()
    near = pendulum.dynamics(pendulum.x0[None], np.zeros((1, 1)))[0]  # one step from q0
    assert planner.plan.act(near, 0).inside
    warm = task_settings.start_plan(planner, near, 10**9)
    assert not warm.cold and warm.plan.origin_ns == 10**9 and planner.started
    planner = RecedingHorizon(pendulum, {'warmup_iterations': 40})
    planner.warm_up()
    far = pendulum.x0 + np.array([0.3, 0.0])
    assert not planner.plan.act(far, 0).inside
    cold = task_settings.start_plan(planner, far, 10**9)
    assert cold.cold and cold.iterations == 40
