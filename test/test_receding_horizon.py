"""Receding-horizon replanning: stamps to steps, warm starts, failures (ROS-free)."""
import numpy as np
import pytest

from i2c_ros import tasks
from i2c_ros.receding_horizon import RecedingHorizon, SolverError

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
