"""Kinematics of URDF tasks: against Pinocchio, finite differences and the task's features."""
from __future__ import annotations

import numpy as np
import pytest

pin = pytest.importorskip('pinocchio')
pytest.importorskip('example_robot_data')

from i2c_ros import tasks  # noqa: E402
from i2c_ros.tasks.robots import load_robot, ur5_reach, urdf_task  # noqa: E402
from i2c_ros.tasks.robots.kinematics import (  # noqa: E402
    KinematicsError,
    frame_jacobian,
    frame_pose,
    gravity_torque,
    inverse_kinematics,
    joint_origins,
    matrix_quaternion,
    quaternion_matrix,
    rotation_angle,
)


@pytest.fixture(scope='module')
def ur5() -> tasks.Task:
    return ur5_reach()


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    return np.asarray(pin.exp3(np.asarray(axis, float) / np.linalg.norm(axis) * angle))


def test_frame_pose_is_pinocchios_tool0_and_the_tasks_point(ur5: tasks.Task) -> None:
    robot = load_robot('ur5')
    data = robot.model.createData()
    q = np.array([0.3, -1.0, 1.2, -0.4, 0.7, 2.0])
    p, R = frame_pose(ur5, q)
    pin.framesForwardKinematics(robot.model, data, q)
    tool = data.oMf[robot.model.getFrameId('tool0')]
    np.testing.assert_allclose(p, tool.translation, atol=1e-12)
    np.testing.assert_allclose(R, tool.rotation, atol=1e-12)
    np.testing.assert_allclose(p, ur5.phi(np.concatenate([q, np.zeros(6)])[None])[0, 12:],
                               atol=1e-12)
    origins = joint_origins(ur5, q)
    np.testing.assert_allclose(origins, [data.oMi[j].translation for j in range(1, 7)],
                               atol=1e-12)


def test_frame_jacobian_matches_finite_differences(ur5: tasks.Task) -> None:
    q, h = np.array([0.1, -1.3, 1.5, -1.7, -1.4, 0.3]), 1e-6
    J = frame_jacobian(ur5, q)
    p, R = frame_pose(ur5, q)
    for j, e in enumerate(np.eye(6)):
        (pp, Rp), (pm, Rm) = frame_pose(ur5, q + h * e), frame_pose(ur5, q - h * e)
        np.testing.assert_allclose(J[:3, j], (pp - pm) / (2 * h), atol=1e-8)
        omega = (Rp - Rm) / (2 * h) @ R.T  # skew(omega) in the base axes
        np.testing.assert_allclose(J[3:, j], [omega[2, 1], omega[0, 2], omega[1, 0]],
                                   atol=1e-8)


def test_gravity_torque_is_rnea_at_rest(ur5: tasks.Task) -> None:
    robot = load_robot('ur5')
    q = np.array([0.2, -0.9, 1.1, -1.0, 0.5, 0.0])
    rnea = pin.rnea(robot.model, robot.model.createData(), q, np.zeros(6), np.zeros(6))
    np.testing.assert_allclose(gravity_torque(ur5, q), rnea, atol=1e-12)
    assert np.abs(rnea).max() > 1.0


def test_gravity_torque_is_of_the_actuated_joints_only() -> None:
    task = urdf_task('ur5', frame='tool0', actuated=['shoulder_lift_joint', 'elbow_joint'])
    q = np.array([0.0, -1.0, 1.0, 0.0, 0.0, 0.0])
    full = pin.computeGeneralizedGravity(load_robot('ur5').model,
                                         load_robot('ur5').model.createData(), q)
    np.testing.assert_allclose(gravity_torque(task, q), full[[1, 2]], atol=1e-12)


def test_inverse_kinematics_reaches_a_pose_within_the_limits(ur5: tasks.Task) -> None:
    R = quaternion_matrix([1.0, 0.0, 0.0, 0.0])
    target = np.array([0.3, -0.3, 0.4])
    q = inverse_kinematics(ur5, ur5.x0[:6], target, R)
    p, Rq = frame_pose(ur5, q)
    assert np.linalg.norm(p - target) < 1e-8 and rotation_angle(Rq, R) < 1e-8
    lower, upper = np.array(ur5.position_limits).T
    assert np.all((q >= lower) & (q <= upper))
    position_only = inverse_kinematics(ur5, ur5.x0[:6], target)
    assert np.linalg.norm(frame_pose(ur5, position_only)[0] - target) < 1e-8


def test_rotations_and_quaternions() -> None:
    R = _rotation(np.array([1.0, 2.0, -0.5]), 0.7)
    for angle in (1e-9, 1e-4, 0.3, 3.0):
        Ra = R @ _rotation(np.array([0.2, -1.0, 0.4]), angle)
        assert rotation_angle(Ra, R) == pytest.approx(angle, rel=1e-6)
    quaternion = matrix_quaternion(R)
    assert quaternion[3] >= 0.0 and np.linalg.norm(quaternion) == pytest.approx(1.0)
    np.testing.assert_allclose(quaternion_matrix(quaternion), R, atol=1e-12)
    np.testing.assert_allclose(quaternion_matrix([0.0, 0.0, np.sin(0.5), np.cos(0.5)]),
                               _rotation(np.array([0.0, 0.0, 1.0]), 1.0), atol=1e-12)


def test_the_reach_bound_holds_for_every_posture(ur5: tasks.Task) -> None:
    arm = ur5.arm
    rng = np.random.default_rng(0)
    distances = [np.linalg.norm(frame_pose(ur5, q)[0] - arm.centre)
                 for q in rng.uniform(-np.pi, np.pi, (400, 6))]
    assert max(distances) <= arm.reach
    assert max(distances) > 0.7 * arm.reach  # a bound, not a wild one
    assert arm.base_frame == 'world'


def test_a_task_without_a_robot_is_refused_in_one_line() -> None:
    with pytest.raises(KinematicsError, match='no robot model'):
        frame_pose(tasks.pendulum(), np.zeros(1))
    with pytest.raises(KinematicsError, match='no end-effector frame'):
        frame_pose(urdf_task('ur5'), np.zeros(6))
    with pytest.raises(KinematicsError, match='6 finite joint positions'):
        gravity_torque(ur5_reach(), np.full(6, np.nan))
