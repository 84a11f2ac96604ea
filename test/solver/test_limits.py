"""Chance-constrained joint limits: the tightening follows the posterior it is solved from."""
from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip('pinocchio')
pytest.importorskip('example_robot_data')

from i2c_ros import tasks  # noqa: E402
from i2c_ros.solver.i2c import I2C  # noqa: E402
from i2c_ros.solver.limits import planned_violation, solve_within_limits  # noqa: E402
from i2c_ros.tasks.robots import joint_limits as jl  # noqa: E402

FAST = dict(inference='linearize', mode='feedback', schedule='expert')


@pytest.fixture(scope='module')
def limited() -> tasks.Task:
    return tasks.make('ur5_reach_limited')


def test_one_round_tightens_by_the_quantile_of_the_first_posterior(limited: tasks.Task) -> None:
    first = I2C(limited, **FAST).solve(iterations=4)  # type: ignore[arg-type]
    position, velocity = jl.horizon_margins(first.state_cov, 0.95)
    assert np.all(position > 0.0)
    solver, sol = solve_within_limits(I2C(limited, **FAST), 4, rounds=1,  # type: ignore[arg-type]
                                      refine=2)
    applied = solver.task.joint_limits
    assert applied.chance_position == pytest.approx(position, rel=1e-9)
    assert applied.chance_velocity == pytest.approx(velocity, rel=1e-9)
    lo, up, _ = applied.bounds()
    assert lo[1] == pytest.approx(limited.joint_limits.lower[1] + position[1])
    assert sol.iterations == 6


def test_without_a_confidence_it_is_one_plain_solve() -> None:
    task = tasks.make('ur5_reach_limited', {'limit_confidence': None})
    solver = I2C(task, **FAST)  # type: ignore[arg-type]
    same, sol = solve_within_limits(solver, 3)
    assert same is solver and sol.iterations == 3
    assert np.all(same.task.joint_limits.chance_position == 0.0)


def test_planned_violation_is_per_joint_and_zero_without_limits(limited: tasks.Task) -> None:
    solver = I2C(limited, **FAST)  # type: ignore[arg-type]
    sol = solver.solve(iterations=3)
    positions, velocities = planned_violation(solver, sol)
    assert positions.shape == velocities.shape == (6,)
    assert np.all((positions >= 0.0) & (positions <= 1.0))
    per_step, _ = jl.planned_violation(limited.joint_limits, sol.state_mean, sol.state_cov)
    assert positions == pytest.approx(per_step.max(axis=0))
    bare = I2C(tasks.make('ur5_reach', {'joint_limits': False}), **FAST)  # type: ignore[arg-type]
    assert np.all(planned_violation(bare, bare.solve(iterations=1))[0] == 0.0)
