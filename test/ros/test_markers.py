"""Which tasks have visual points for ``plan_markers`` (none drawn from joint angles), and the
URDF markers: the robot's links and joints, the tool path, its ellipsoids and the goal."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from i2c_ros import tasks
from i2c_ros.ros import markers


def test_the_pendulum_and_the_cartpole_draw_places_in_metres():
    tip = markers.visual_points(tasks.pendulum())(np.array([[0.0, 0.0], [np.pi / 2, 0.0]]))
    assert tip.shape == (2, 1, 3)
    assert np.allclose(tip[0, 0], [0.0, 0.0, 1.0]) and np.allclose(tip[1, 0], [1.0, 0.0, 0.0])
    cart = markers.visual_points(tasks.cartpole())(np.array([[0.3, 0.0, 0.0, 0.0]]))
    assert np.allclose(cart[0, 0], [0.3, 0.0, 0.0]) and cart[0, 1, 2] > 0.5


def test_a_task_without_visual_points_draws_nothing():
    """A robot's state holds joint angles: never drawn as x, y, z in metres."""
    pendulum = tasks.pendulum()
    arm = dataclasses.replace(pendulum, name='two_link_arm')
    assert markers.visual_points(arm) is None
    assert markers.visual_points(tasks.make('linear_covariance')) is None


def test_a_task_subclass_gives_its_own_visual_points():
    @dataclasses.dataclass(frozen=True)
    class WithPoints(tasks.Task):
        def visual_points(self, xs: np.ndarray) -> np.ndarray:
            return np.stack([xs[:, :1] * 0.0 + 2.0, xs[:, :1], xs[:, :1] * 0.0], axis=-1)

    base = tasks.pendulum()
    task = WithPoints(**{f.name: getattr(base, f.name) for f in dataclasses.fields(base)})
    points = markers.visual_points(task)
    assert points is not None
    assert np.allclose(points(np.array([[0.5, 0.0]]))[0, 0], [2.0, 0.5, 0.0])


# ------------------------------------------------------------------ URDF tasks

def _ur5():
    pytest.importorskip('pinocchio')
    pytest.importorskip('example_robot_data')
    return tasks.make('ur5_reach')


def _by_ns(msg) -> dict[str, list]:
    out: dict[str, list] = {}
    for m in msg.markers:
        out.setdefault(m.ns, []).append(m)
    return out


def _xyz(p) -> np.ndarray:
    return np.array([p.x, p.y, p.z])


def test_the_robot_is_drawn_link_by_link_from_its_joint_origins_in_the_root_frame():
    from i2c_ros.tasks.robots.kinematics import frame_pose, joint_origins

    ur5 = _ur5()
    q = ur5.x0[:6] + 0.1
    msg = markers.arm_markers(ur5, np.concatenate([q, np.zeros(6)]), 123_000_000_456)
    links, joints = msg.markers
    assert {m.header.frame_id for m in msg.markers} == {'world'} == {ur5.arm.base_frame}
    assert (links.ns, links.type, joints.ns, joints.type) == (
        'links', links.LINE_LIST, 'joints', joints.SPHERE_LIST)
    assert (links.header.stamp.sec, links.header.stamp.nanosec) == (123, 456)
    origins = joint_origins(ur5, q)
    segments = np.array([_xyz(p) for p in links.points]).reshape(-1, 2, 3)
    assert len(segments) == 6 + 1  # a link per joint, and the last joint to the tool point
    assert np.allclose(segments[0], [np.zeros(3), origins[0]])  # the root's origin first
    for j in range(1, 6):  # the chain: each joint from its parent
        assert np.allclose(segments[j], [origins[j - 1], origins[j]])
    assert np.allclose(segments[-1], [origins[5], frame_pose(ur5, q)[0]])
    assert np.allclose([_xyz(p) for p in joints.points], origins)
    # a tree: each joint's link from its own parent
    tree = markers.robot_markers(np.eye(3), [-1, 0, 0], 0, 'base')
    pairs = np.array([_xyz(p) for p in tree.markers[0].points]).reshape(-1, 2, 3)
    assert np.allclose(pairs[2], [[1, 0, 0], [0, 0, 1]])
    assert tree.markers[0].header.frame_id == 'base'


def test_no_robot_markers_from_a_bad_state_or_without_a_robot():
    ur5 = _ur5()
    assert markers.arm_markers(ur5, np.full(12, np.nan), 0).markers == []
    assert markers.arm_markers(tasks.pendulum(), np.zeros(2), 0).markers == []
    assert markers.robot_markers(np.full((2, 3), np.inf), [-1, 0], 0, 'w').markers == []


def test_a_urdf_plan_draws_the_tool_path_its_exact_ellipsoids_and_the_goal_in_the_root_frame():
    from i2c_ros.tasks.robots.kinematics import frame_jacobian, frame_pose

    ur5 = _ur5()
    points = markers.visual_points(ur5)
    assert isinstance(points, markers.FramePoints)
    steps = 5
    means = np.tile(ur5.x0, (steps, 1))
    means[:, 0] = np.linspace(0.0, 0.4, steps)  # the shoulder pans
    covs = np.tile(np.diag([1e-4] * 6 + [1e-2] * 6), (steps, 1, 1))
    msg = markers.plan_markers(points, means, covs, 7, 'ignored_frame')
    assert {m.header.frame_id for m in msg.markers} == {'world'}
    groups = _by_ns(msg)
    assert msg.markers[0].action == msg.markers[0].DELETEALL
    (path,) = groups['path']
    tool = np.array([frame_pose(ur5, x[:6])[0] for x in means])
    assert np.allclose([_xyz(p) for p in path.points], tool)
    # each ellipsoid: the 2-sigma region of J_p Sigma_q J_p' (velocities do not move the tool)
    t = 2
    J = frame_jacobian(ur5, means[t, :6])[:3]
    lam = np.linalg.eigvalsh(J @ covs[t, :6, :6] @ J.T)
    ellipse = next(m for m in groups['covariance'] if m.id == t)
    assert sorted([ellipse.scale.x, ellipse.scale.y, ellipse.scale.z]) == pytest.approx(
        np.maximum(4.0 * np.sqrt(lam), markers.MIN_SCALE), rel=1e-6)
    assert np.allclose(_xyz(ellipse.pose.position), tool[t])
    (goal,) = groups['goal']
    assert np.allclose(_xyz(goal.pose.position), [0.45, 0.25, 0.45])  # the task's target
    assert 'goal_axes' not in groups  # a position goal: no orientation drawn


def test_the_goal_follows_the_planners_task_and_shows_an_orientation_as_axes():
    from i2c_ros.planner.goals import apply_goal, pose_goal

    _ur5()
    ur5 = tasks.make('ur5_reach', {'orientation_weight': 100.0})
    quaternion = np.array([1.0, 0.0, 0.0, 0.0])  # tool z pointing down
    moved = apply_goal(ur5, pose_goal([0.4, 0.1, 0.3], quaternion), ur5.x0)
    points = markers.visual_points(ur5)
    means, covs = np.tile(ur5.x0, (3, 1)), np.tile(np.eye(12) * 1e-6, (3, 1, 1))
    groups = _by_ns(markers.plan_markers(points, means, covs, 7, 'world', task=moved))
    assert np.allclose(_xyz(groups['goal'][0].pose.position), [0.4, 0.1, 0.3])
    arrows = sorted(groups['goal_axes'], key=lambda m: m.id)
    assert len(arrows) == 3 and all(a.type == a.ARROW for a in arrows)
    directions = [_xyz(a.points[1]) - _xyz(a.points[0]) for a in arrows]
    expected = np.diag([1.0, -1.0, -1.0]) * markers.AXIS_LENGTH  # 180 deg about x
    assert np.allclose(directions, expected, atol=1e-12)
    assert [(a.color.r, a.color.g, a.color.b) for a in arrows] == [(1, 0, 0), (0, 1, 0), (0, 0, 1)]


def test_no_goal_is_drawn_from_non_finite_numbers():
    assert markers.goal_markers(np.array([np.nan, 0.0, 0.0]), None, 0, 'w') == []
    only_sphere = markers.goal_markers(np.zeros(3), np.array([np.nan, 0, 0, 1]), 0, 'w')
    assert [m.ns for m in only_sphere] == ['goal']
