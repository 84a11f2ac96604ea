"""The animation's geometry: the projection, the views of flat and spatial arms, the goals."""
from __future__ import annotations

import math

import numpy as np
import pytest

from i2c_ros import tasks
from i2c_ros.analysis.scene import POLE_LENGTH, SceneError, View, scene_of


def test_a_view_projects_its_two_axes_with_z_up_on_the_panel():
    view = View((0, 2), 'front', 0, 24, 320, 300).fitted((0.5, 0.3), 100.0)
    u, v = view.project(np.array([0.6, 9.0, 0.4]))  # y is not seen from the front
    assert (u, v) == pytest.approx((160 + 10, 24 + 150 - 10))
    top = View((0, 1), 'top', 320, 24, 320, 300).fitted((0.0, 0.0), 50.0)
    assert top.project(np.array([[0.0, 1.0, 5.0]]))[0] == pytest.approx((480, 174 - 50))


def test_the_toys_are_drawn_in_their_plane_with_theta_zero_up():
    pendulum = tasks.make('pendulum')
    scene = scene_of(pendulum, np.array([[0.0, 0.0], [math.pi / 2, 0.0]]))
    assert scene.plane() == (0, 2)
    assert scene.frames[0].tool == pytest.approx([0.0, 0.0, 1.0])
    assert abs(scene.frames[1].tool[0]) == pytest.approx(1.0)
    cartpole = tasks.make('cartpole')
    scene = scene_of(cartpole, np.array([[0.25, 0.0, 0.0, 0.0]]),
                     [{'kind': 'joints', 'time_s': 1.0, 'joints': {'cart': -0.3}}])
    assert scene.frames[0].tool == pytest.approx([0.25, 0.0, POLE_LENGTH])
    assert scene.frames[0].polygons[0].mean(axis=0) == pytest.approx([0.25, 0.0, 0.0])
    (at, point), = scene.goals
    assert at == 1.0 and point == pytest.approx([-0.3, 0.0, 0.0])
    assert scene.active_goal(0.5) is None and scene.active_goal(1.0) == 0
    with pytest.raises(SceneError, match="no drawing for task 'linear_covariance'"):
        scene_of(tasks.make('linear_covariance'), np.zeros((1, 2)))


def test_a_flat_arm_gets_one_view_of_its_plane_and_the_ur5_two():
    pytest.importorskip('pinocchio')
    pytest.importorskip('example_robot_data')
    from i2c_ros.tasks.robots.kinematics import frame_pose, joint_origins

    double = tasks.make('double_pendulum')
    swing = np.array([[math.pi, a, 0.0, 0.0] for a in np.linspace(0.0, math.pi, 5)])
    scene = scene_of(double, swing)
    assert scene.plane() == (1, 2)  # it swings in y-z
    (view,) = scene.layout(640, 344, 24)
    assert view.axes == (1, 2) and view.width == 640
    ur5 = tasks.make('ur5_reach')
    q = ur5.x0[:6]
    scene = scene_of(ur5, ur5.x0[None])
    assert scene.plane() is None and [v.axes for v in scene.layout(640, 344, 24)] == [
        (0, 2), (0, 1)]
    frame = scene.frames[0]
    origins = joint_origins(ur5, q)
    assert frame.joints == pytest.approx(origins)
    assert frame.tool == pytest.approx(frame_pose(ur5, q)[0])
    assert frame.segments[0][0] == pytest.approx(np.zeros(3))  # from the base
    assert frame.segments[2] == pytest.approx(np.stack([origins[1], origins[2]]))
    assert frame.segments[-1][1] == pytest.approx(frame.tool)
    (at, target), = scene.goals  # no recorded goal: the task's own target, from the start
    index = ur5.target_position_index
    assert at == -math.inf and target == pytest.approx(ur5.z_target[index:index + 3])
    moved = q.copy()
    moved[0] = 0.5
    joints = {'kind': 'joints', 'time_s': 2.0,
              'joints': {'shoulder_pan_joint': 0.5, 'no_such_joint': 1.0}}
    scene = scene_of(ur5, ur5.x0[None], [joints, {'kind': 'pose', 'time_s': 3.0,
                                                  'position': [0.1, 0.2, 0.3]}])
    assert [g[0] for g in scene.goals] == [2.0, 3.0]
    assert scene.goals[0][1] == pytest.approx(frame_pose(ur5, moved)[0])
    assert scene.goals[1][1] == pytest.approx([0.1, 0.2, 0.3])
