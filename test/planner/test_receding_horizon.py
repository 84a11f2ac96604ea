"""Receding-horizon replanning: stamps to steps, warm starts, failures (ROS-free)."""
from dataclasses import replace

import numpy as np
import pytest

from i2c_ros import tasks
from i2c_ros.planner.policy_steps import AUTO
from i2c_ros.planner.receding_horizon import Plan, RecedingHorizon, SolverError
from i2c_ros.solver.options import OptionsError, PlannerOptions, SolverOptions

DT_NS = 50_000_000
OPTIONS = {'iterations_per_replan': 3, 'warmup_iterations': 30, 'alpha_max': 1.0}


@pytest.fixture
def planner():
    return RecedingHorizon(tasks.pendulum(horizon=30), OPTIONS)


def test_the_plan_index_follows_the_stamp(planner):
    planner.warm_up()
    assert planner.plan.origin_ns is None and planner.plan.index(123) == 0
    planner.adopt_origin(1_000 * DT_NS)
    plan = planner.plan
    assert plan.index(1_000 * DT_NS) == 0
    assert plan.index(1_003 * DT_NS + DT_NS // 3) == 3
    assert plan.index(999 * DT_NS) == 0
    assert plan.index(5_000 * DT_NS) == plan.policy.horizon - 1


def test_warm_start_shifts_by_the_elapsed_steps_and_swaps_the_plan(planner):
    first = planner.warm_up()
    assert first.cold and first.iterations == 30
    planner.adopt_origin(0)
    old = planner.plan
    x = old.solution.state_mean[2]
    result = planner.replan(x, 2 * DT_NS)
    assert not result.cold and result.shift == 2 and result.iterations == 3
    assert planner.plan is result.plan and planner.plan is not old
    assert planner.plan.origin_ns == 2 * DT_NS
    np.testing.assert_allclose(planner.plan.solution.state_mean[0], x, atol=1e-2)


def test_predict_ahead_solves_from_the_next_state_under_the_current_command():
    planner = RecedingHorizon(tasks.pendulum(horizon=30), {**OPTIONS, 'predict_ahead': True})
    planner.warm_up()
    planner.adopt_origin(0)
    old = planner.plan
    x = old.solution.state_mean[2] + np.array([0.05, -0.1])
    u = old.act(x, 2 * DT_NS).u
    ahead = planner.task.dynamics(x[None], u[None])[0]
    result = planner.replan(x, 2 * DT_NS)
    assert result.shift == 3 and planner.plan.origin_ns == 3 * DT_NS
    start = planner.plan.solution.state_mean[0]  # the posterior of the given start
    assert np.abs(start - ahead).max() < 1e-3 < np.abs(ahead - x).max()


def test_refreshed_warm_start_resets_the_conditional_input_covariance(planner):
    planner.warm_up()
    sol = planner.plan.solution
    fresh = planner._refreshed(sol)
    nx = 2
    S = fresh.joint_cov
    K = S[:, nx:, :nx] @ np.linalg.inv(S[:, :nx, :nx])
    cond = S[:, nx:, nx:] - np.einsum('tij,tkj->tik', K, S[:, nx:, :nx])
    np.testing.assert_allclose(cond, np.broadcast_to(planner.solver.input_prior_cov,
                                                     cond.shape), rtol=1e-6)
    np.testing.assert_allclose(fresh.joint_mean, sol.joint_mean)


def test_a_failed_replan_keeps_the_last_plan_and_restarts_cold(planner):
    planner.warm_up()
    planner.adopt_origin(0)
    good = planner.plan
    base = planner.task

    def broken(x, u):
        return np.full_like(x, np.nan)

    planner.solver.task = base.with_options(dynamics=broken, compiled=None)
    planner.solver.compiled = False
    with pytest.raises(SolverError):
        planner.replan(base.x0, DT_NS)
    assert planner.plan is good
    planner.solver.task = base
    planner.solver.compiled = True
    again = planner.replan(base.x0, 2 * DT_NS)
    assert again.cold and again.iterations == 30


def test_a_cold_option_restarts_cold_and_a_warm_one_keeps_the_plan(planner):
    planner.warm_up()
    planner.adopt_origin(0)
    planner.configure({'iterations_per_replan': 5, 'replan_rate': 7.0})
    assert planner.plan is not None
    warm = planner.replan(planner.task.x0, DT_NS)
    assert not warm.cold and warm.iterations == 5
    planner.configure({'alpha': 0.02})
    cold = planner.replan(planner.task.x0, 2 * DT_NS)
    assert cold.cold and cold.iterations == 30 and planner.solver.alpha0 == 0.02


def test_a_bad_option_is_refused_with_its_reason_and_changes_nothing(planner):
    planner.warm_up()
    before, plan = planner.options, planner.plan
    with pytest.raises(OptionsError) as err:
        planner.configure({'alpha_damping': 2.0, 'iterations_per_replan': True,
                           'horizon': 40})
    assert err.value.reasons == {
        'alpha_damping': 'alpha_damping must be in [0.0, 1.0], got 2.0',
        'iterations_per_replan': 'iterations_per_replan must be an integer, got True'}
    assert planner.options is before and planner.plan is plan and planner.task.horizon == 30


def test_an_options_object_replaces_the_options_and_zero_means_no_ceiling():
    options = PlannerOptions(warmup_iterations=12, solver=SolverOptions(alpha_max=0.0))
    planner = RecedingHorizon(tasks.pendulum(horizon=30), options)
    assert planner.options is options and planner.solver.options is options.solver
    assert planner.solver.alpha_ceiling == np.inf
    assert planner.warm_up().iterations == 12
    assert RecedingHorizon(tasks.pendulum(horizon=30)).solver.alpha_ceiling == 1.0


UR5_OPTIONS = {'inference': 'linearize', 'mode': 'feedback', 'warmup_iterations': 40,
               'iterations_per_replan': 5}
UR5_DT_NS = 20_000_000


@pytest.fixture(scope='module')
def ur5_task():
    pytest.importorskip('pinocchio')
    pytest.importorskip('example_robot_data')
    from i2c_ros.tasks.robots import ur5_reach

    return ur5_reach(orientation_weight=100.0)


def _run(planner, x, steps, replan_every=5, start=0):
    """Closed loop on the planning model: a replan every ``replan_every`` steps."""
    task = planner.task
    for i in range(start, start + steps):
        if i % replan_every == 0:
            planner.replan(x, i * UR5_DT_NS)
        u = planner.plan.act(x, i * UR5_DT_NS).u
        x = task.dynamics(x[None], u[None])[0]
    return x


def test_a_new_goal_takes_effect_at_the_next_replan_and_is_reached(ur5_task):
    from i2c_ros.planner.goals import goal_error, goal_reached, pose_goal

    planner = RecedingHorizon(ur5_task, UR5_OPTIONS)
    planner.warm_up()
    x = _run(planner, ur5_task.x0.copy(), 10)
    goal = pose_goal([0.3, -0.35, 0.5], [1.0, 0.0, 0.0, 0.0])
    before = planner.plan
    task = planner.set_goal(goal, x)
    assert planner.pending and planner.plan is before and planner.task is not task
    result = planner.replan(x, 10 * UR5_DT_NS)
    assert not result.cold and not planner.pending and planner.base_task is task
    assert planner.solver.task.compiled is ur5_task.compiled
    final = planner.plan.solution.state_mean[-1]
    assert not np.allclose(final, before.solution.state_mean[-1], atol=1e-3)
    x = _run(planner, x, 140, start=10)
    distance, angle = goal_error(task, goal, x)
    assert distance < 0.005 and angle < 0.05
    assert goal_reached((distance, angle), 0.005, 0.05)


def test_a_weight_change_changes_the_next_plan(ur5_task):
    twins = [RecedingHorizon(ur5_task, UR5_OPTIONS) for _ in range(2)]
    for planner in twins:
        planner.warm_up()
        planner.adopt_origin(0)
    x = twins[0].plan.solution.state_mean[1]
    same = [p.replan(x, UR5_DT_NS).plan.policy.k for p in twins]
    np.testing.assert_array_equal(same[0], same[1])
    twins[1].set_weights(position_weight=10.0, velocity_weight=5.0)
    plans = [p.replan(x, 2 * UR5_DT_NS).plan for p in twins]
    assert twins[1].solver.task.Q[12, 12] == 10.0 and twins[0].solver.task.Q[12, 12] == 1e4
    assert np.abs(plans[0].policy.k - plans[1].policy.k).max() > 1e-2


def test_the_first_plan_is_solved_from_the_first_received_state(ur5_task):
    planner = RecedingHorizon(ur5_task, UR5_OPTIONS)
    planner.warm_up()
    assert not planner.started
    x = np.concatenate([ur5_task.x0[:6] + 0.3, np.zeros(6)])
    result = planner.first_plan(x, 7 * UR5_DT_NS)
    assert result.cold and result.iterations == 40 and planner.started
    assert planner.plan.origin_ns == 7 * UR5_DT_NS
    np.testing.assert_array_equal(planner.plan.solution.x0, x)
    u = planner.plan.act(x, 7 * UR5_DT_NS).u
    assert np.all(np.isfinite(u)) and np.all(np.abs(u) <= ur5_task.u_max)


def test_a_bad_goal_or_task_changes_nothing(ur5_task):
    from i2c_ros.planner.goals import GoalError, pose_goal

    planner = RecedingHorizon(ur5_task, UR5_OPTIONS)
    with pytest.raises(GoalError, match='beyond its reach'):
        planner.set_goal(pose_goal([3.0, 0.0, 0.0]), ur5_task.x0)
    assert not planner.pending
    with pytest.raises(ValueError, match="differs from 'ur5_reach' in \\['nx', 'nu'"):
        planner.set_task(tasks.pendulum())
    assert not planner.pending and planner.next_task() is ur5_task


def test_a_replan_without_joint_limits_reports_no_planned_violation(planner):
    result = planner.warm_up()
    assert result.planned_violation_max == 0.0


def test_a_replan_reports_the_largest_planned_violation_of_positions_and_velocities():
    pytest.importorskip('pinocchio')
    pytest.importorskip('example_robot_data')
    from i2c_ros.planner.receding_horizon import violation_max
    from i2c_ros.tasks.robots import joint_limits as jl
    from i2c_ros.tasks.robots import ur5_reach_limited

    task = ur5_reach_limited()
    planner = RecedingHorizon(task, {'horizon': 20, 'warmup_iterations': 10,
                                     'iterations_per_replan': 2})
    planner.warm_up()
    planner.adopt_origin(0)
    result = planner.replan(planner.plan.solution.state_mean[1], UR5_DT_NS)
    sol = result.plan.solution
    positions, velocities = jl.planned_violation(task.joint_limits, sol.state_mean,
                                                 sol.state_cov)
    assert result.planned_violation_max == max(positions.max(), velocities.max())
    # the reach drives the shoulder lift towards its tightened lower limit
    assert 0.05 < result.planned_violation_max <= 1.0
    # a velocity planned at its limit: the value is the velocities' (one half) here
    limits, n = task.joint_limits, task.nx // 2
    mean = sol.state_mean.copy()
    mean[:, :n] = 0.5 * (np.maximum(limits.lower, -3.0) + np.minimum(limits.upper, 3.0))
    mean[:, n + 3] = limits.velocity[3]
    tiny = np.broadcast_to(1e-6 * np.eye(task.nx), sol.state_cov.shape)
    at_limit = replace(sol, state_mean=mean, state_cov=tiny)
    assert violation_max(planner.solver, at_limit) == pytest.approx(0.5)


def test_a_plan_message_takes_the_policy_steps_setting(solutions):
    """-1: four replan periods of steps and the margin (44 for the cartpole at 25 Hz)."""
    task, sol = solutions['cartpole']
    plan = Plan(sol, sol.policy, 1_700_000_000 * 10 ** 9, 4_000_000)
    auto = plan.message(AUTO, 'float32', 1 / 25.0)
    assert auto.steps == 44 and auto.dtype == 'float32' and auto.span_ns == 176_000_000
    assert plan.message(AUTO, period_s=0.5).steps == 100  # 504 wanted: cut to the horizon
    assert plan.message(0).steps == 100 and plan.message(7).steps == 7
    with pytest.raises(ValueError, match='must be positive'):
        plan.message(AUTO)  # no replan period
    with pytest.raises(ValueError, match='>= -1'):
        plan.message(-2, period_s=0.04)
