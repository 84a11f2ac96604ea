"""Goals at run time: every refusal reason, the targets a goal sets, its error."""
from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip('pinocchio')
pytest.importorskip('example_robot_data')

from i2c_ros import tasks  # noqa: E402
from i2c_ros.planner.goals import (  # noqa: E402
    Goal,
    GoalError,
    apply_goal,
    check_goal,
    goal_error,
    goal_reached,
    joints_goal,
    pose_goal,
)
from i2c_ros.tasks.robots import ur5_reach, urdf_task  # noqa: E402
from i2c_ros.tasks.robots.kinematics import frame_pose, gravity_torque  # noqa: E402

POINT = [0.3, -0.35, 0.5]
DOWN = [1.0, 0.0, 0.0, 0.0]
UR5_JOINTS = ('shoulder_pan_joint', 'shoulder_lift_joint', 'elbow_joint', 'wrist_1_joint',
              'wrist_2_joint', 'wrist_3_joint')


@pytest.fixture(scope='module')
def ur5() -> tasks.Task:
    """The UR5 reach with the orientation feature (weight 50), no orientation goal yet."""
    return ur5_reach(orientation_weight=50.0)


def _joints(**changes: float) -> dict[str, float]:
    q = dict(zip(UR5_JOINTS, (0.0, -1.0, 1.2, -1.5, -1.5, 0.0)))
    q.update(changes)
    return q


BAD = [
    (pose_goal([np.nan, 0.0, 0.5]), 'goal position must be 3 finite numbers'),
    (pose_goal([0.1, 0.2]), 'goal position must be 3 finite numbers'),
    (pose_goal(POINT, [np.inf, 0.0, 0.0, 1.0]), 'goal orientation must be 4 finite'),
    (pose_goal(POINT, [0.5, 0.0, 0.0, 0.5]), 'not a unit quaternion (norm 0.7071'),
    (pose_goal(POINT, frame_id='tool0'), "goal frame 'tool0' cannot be transformed"),
    (pose_goal([2.0, 0.0, 0.5]), 'beyond its reach of 1.24 m'),
    (joints_goal(_joints(gripper=0.0)), "unknown goal joints ['gripper']"),
    (joints_goal({j: 0.0 for j in UR5_JOINTS[:5]}), "goal joints ['wrist_3_joint'] missing"),
    (joints_goal(_joints(elbow_joint=7.0)), "'elbow_joint' position 7 is outside its limits"),
    (joints_goal(_joints(elbow_joint=np.nan)), "goal joint 'elbow_joint' must be finite"),
    (joints_goal(_joints(), {'elbow_joint': np.inf}), "'elbow_joint' must be finite"),
    (joints_goal(_joints(), {'elbow_joint': 9.0}), 'velocity 9 is beyond its limit 3.15'),
    (joints_goal(_joints(), {'tool': 0.0}), "velocities of unknown joints ['tool']"),
    (Goal('twist'), "goal kind must be one of ('pose', 'joints'), got 'twist'"),
]


@pytest.mark.parametrize('goal,reason', BAD)
def test_each_bad_goal_is_refused_with_one_line_naming_the_reason(
        ur5: tasks.Task, goal: Goal, reason: str) -> None:
    with pytest.raises(GoalError) as error:
        check_goal(ur5, goal)
    assert reason in str(error.value) and '\n' not in str(error.value)
    with pytest.raises(GoalError):
        apply_goal(ur5, goal, ur5.x0)


@pytest.mark.parametrize('make,goal,reason', [
    (tasks.pendulum, pose_goal(POINT), "'pendulum' takes no pose goal"),
    (tasks.pendulum, joints_goal({'pendulum': 0.0}), "'pendulum' takes no joints goal"),
    (tasks.cartpole, pose_goal(POINT), "'cartpole' takes no pose goal"),
    (tasks.cartpole, joints_goal({'cart': 0.1, 'pole': 0.0}), "unknown goal joints ['pole']"),
    (ur5_reach, pose_goal(POINT, DOWN), "'ur5_reach' takes no orientation goal"),
    (lambda: urdf_task('ur5'), pose_goal(POINT), 'takes no pose goal (no end-effector'),
])
def test_a_task_without_that_kind_of_goal_refuses_it(make, goal: Goal, reason: str) -> None:
    with pytest.raises(GoalError, match=None) as error:
        check_goal(make(), goal)
    assert reason in str(error.value)


def test_the_base_frame_and_an_empty_frame_are_taken_and_a_zero_quaternion_is_none(
        ur5: tasks.Task) -> None:
    for frame in ('', 'world'):
        check_goal(ur5, pose_goal(POINT, [0.0, 0.0, 0.0, 0.0], frame))
    assert pose_goal(POINT, [0.0] * 4).orientation is None
    check_goal(ur5, pose_goal(POINT, [0.7071, 0.7071, 0.0, 0.0]))  # four typed digits


def test_a_pose_goal_sets_posture_point_and_torque_targets(ur5: tasks.Task) -> None:
    task = apply_goal(ur5, pose_goal(POINT), ur5.x0)
    n = 6
    q = task.zT_target[:n]
    np.testing.assert_allclose(frame_pose(task, q)[0], POINT, atol=1e-8)
    np.testing.assert_array_equal(task.zT_target[12:15], POINT)
    np.testing.assert_array_equal(task.z_target[:task.nphi], task.zT_target)
    np.testing.assert_array_equal(task.zT_target[n:2 * n], 0.0)
    np.testing.assert_allclose(task.z_target[task.nphi:], np.clip(
        gravity_torque(task, q), task.u_min, task.u_max), atol=1e-12)
    assert task.compiled is ur5.compiled and task.target_orientation is None
    np.testing.assert_array_equal(task.Q, ur5.Q)
    assert not np.array_equal(ur5.zT_target[12:15], POINT)  # the given task is unchanged


def test_an_orientation_goal_turns_its_weight_on_and_a_position_goal_off(
        ur5: tasks.Task) -> None:
    oriented = apply_goal(ur5, pose_goal(POINT, DOWN), ur5.x0)
    i = oriented.target_orientation_index
    np.testing.assert_array_equal(np.diag(oriented.Q)[i:i + 9], 50.0)
    np.testing.assert_array_equal(np.diag(oriented.Qf)[i:i + 9], 500.0)
    assert oriented.target_orientation == (1.0, 0.0, 0.0, 0.0)
    np.testing.assert_allclose(oriented.zT_target[i:i + 9] * np.sqrt(2.0),
                               np.diag([1.0, -1.0, -1.0]).ravel(order='F'), atol=1e-12)
    x = np.concatenate([oriented.zT_target[:6], np.zeros(6)])
    distance, angle = goal_error(oriented, pose_goal(POINT, DOWN), x)
    assert distance < 1e-8 and angle < 1e-8
    plain = apply_goal(oriented, pose_goal(POINT), x)
    np.testing.assert_array_equal(np.diag(plain.Q)[i:i + 9], 0.0)
    assert plain.target_orientation is None


def test_a_joints_goal_sets_the_posture_and_the_frame_targets_at_it(ur5: tasks.Task) -> None:
    q = _joints(elbow_joint=1.0)
    task = apply_goal(ur5, joints_goal(q, {'wrist_3_joint': 0.5}), ur5.x0)
    target = np.array(list(q.values()))
    np.testing.assert_array_equal(task.zT_target[:6], target)
    np.testing.assert_array_equal(task.zT_target[6:12], [0.0] * 5 + [0.5])
    p, R = frame_pose(task, target)
    np.testing.assert_allclose(task.zT_target[12:15], p, atol=1e-12)
    np.testing.assert_allclose(task.zT_target[15:], R.ravel(order='F') / np.sqrt(2), atol=1e-12)
    x = np.concatenate([target + [0.0, 0.0, 0.02, 0.0, 0.0, 0.0], np.zeros(6)])
    error = goal_error(task, joints_goal(q), x)
    assert error[0] == 0.0 and error[1] == pytest.approx(0.02)
    assert goal_reached(error, 0.005, 0.05) and not goal_reached(error, 0.005, 0.01)


def test_the_cartpole_takes_a_goal_for_its_cart() -> None:
    cartpole = tasks.cartpole()
    task = apply_goal(cartpole, joints_goal({'cart': 0.4}, {'cart': 0.1}), cartpole.x0)
    assert task.z_target[0] == task.zT_target[0] == 0.4
    assert task.z_target[3] == task.zT_target[3] == 0.1
    np.testing.assert_array_equal(task.z_target[1:3], cartpole.z_target[1:3])
    error = goal_error(task, joints_goal({'cart': 0.4}), np.array([0.1, 0.0, 0.0, 0.0]))
    assert error == (pytest.approx(0.3), None)


def test_goal_error_of_a_pose_goal_and_goal_reached(ur5: tasks.Task) -> None:
    far = goal_error(ur5, pose_goal(POINT, DOWN), ur5.x0)
    assert far[0] > 0.1 and far[1] > 1.0
    assert goal_error(ur5, pose_goal(POINT), ur5.x0)[1] is None
    assert goal_reached((0.004, None), 0.005, 0.05)
    assert not goal_reached((0.006, None), 0.005, 0.05)
    assert not goal_reached((0.004, 0.06), 0.005, 0.05)
    with pytest.raises(GoalError, match='12 finite numbers'):
        apply_goal(ur5, pose_goal(POINT), np.zeros(3))
