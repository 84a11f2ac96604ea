"""Live cost weights: the same function as the task's construction, validated, one line."""
from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip('pinocchio')
pytest.importorskip('example_robot_data')

from i2c_ros import tasks  # noqa: E402
from i2c_ros.planner.goals import apply_goal, pose_goal  # noqa: E402
from i2c_ros.planner.weights import WeightError, apply_weights  # noqa: E402
from i2c_ros.tasks.robots import ur5_reach  # noqa: E402


def test_a_task_given_its_own_weights_is_the_task_and_new_weights_equal_a_new_build() -> None:
    task = ur5_reach()
    same = apply_weights(task, **task.cost_weights.values())
    for name in ('Q', 'R', 'Qf'):
        np.testing.assert_array_equal(getattr(same, name), getattr(task, name))
    changed = apply_weights(task, position_weight=2e3, torque_weight=0.5, terminal_scale=3.0)
    built = ur5_reach(position_weight=2e3, torque_weight=0.5, terminal_scale=3.0)
    for name in ('Q', 'R', 'Qf'):
        np.testing.assert_array_equal(getattr(changed, name), getattr(built, name))
    assert changed.compiled is task.compiled
    assert changed.cost_weights.position_weight == 2e3 and task.Q[12, 12] == 1e4


def test_the_orientation_weight_counts_only_with_an_orientation_goal() -> None:
    task = ur5_reach(orientation_weight=0.0)
    heavier = apply_weights(task, orientation_weight=80.0)
    np.testing.assert_array_equal(np.diag(heavier.Q)[15:], 0.0)  # no orientation goal yet
    oriented = apply_goal(heavier, pose_goal([0.4, 0.2, 0.4], [1.0, 0.0, 0.0, 0.0]), task.x0)
    np.testing.assert_array_equal(np.diag(oriented.Q)[15:], 80.0)
    np.testing.assert_array_equal(np.diag(apply_weights(oriented, orientation_weight=5.0).Q)[15:],
                                  5.0)


@pytest.mark.parametrize('changes,reason', [
    (dict(position_weight=-1.0), 'position_weight must be finite and >= 0'),
    (dict(velocity_weight=float('nan')), 'velocity_weight must be finite and >= 0'),
    (dict(joint_weight='1'), 'joint_weight must be a number'),
    (dict(stiffness=1.0), "unknown cost weights ['stiffness']"),
    (dict(orientation_weight=1.0), "'ur5_reach' has no orientation feature"),
])
def test_bad_weights_are_one_line(changes: dict[str, object], reason: str) -> None:
    with pytest.raises(WeightError) as error:
        apply_weights(ur5_reach(), **changes)  # type: ignore[arg-type]
    assert reason in str(error.value) and '\n' not in str(error.value)


def test_tasks_without_named_weights_are_refused() -> None:
    with pytest.raises(WeightError, match="'cartpole' has no named cost weights"):
        apply_weights(tasks.cartpole(), position_weight=1.0)
