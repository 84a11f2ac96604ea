"""Arrays to messages (i2c_ros.ros.conversions) and back (i2c_ros.wire.decode)."""
from pathlib import Path

import numpy as np
import pytest
import yaml
from rclpy.serialization import deserialize_message
from std_msgs.msg import Float64MultiArray

from i2c_ros import tasks
from i2c_ros.planner.policy_steps import steps_to_send
from i2c_ros.planner.receding_horizon import Plan
from i2c_ros.ros import conversions as c
from i2c_ros.ros.parameters import BY_NAME
from i2c_ros.ros.serialization import serialize
from i2c_ros.wire import decode as layout
from i2c_ros.wire.policy_message import decode_msg, encode

CARTPOLE = tasks.cartpole()
ROOT = Path(__file__).resolve().parents[2]


def test_state_round_trip_in_any_joint_order():
    x = np.array([0.1, 3.0, -0.2, 0.5])
    msg = c.state_to_msg(CARTPOLE, x, 1_500_000_000)
    assert layout.stamp_to_ns(msg.header.stamp) == 1_500_000_000
    msg.name, msg.position, msg.velocity = (['pole', 'cart'], msg.position[::-1],
                                            msg.velocity[::-1])
    np.testing.assert_array_equal(layout.state_from_msg(CARTPOLE, msg), x)


@pytest.mark.parametrize(('edit', 'reason'), [
    (lambda m: setattr(m, 'position', [np.nan, 1.0]), 'non-finite'),
    (lambda m: setattr(m, 'velocity', [0.0]), 'must match'),
    (lambda m: setattr(m, 'name', ['cart', 'elbow']), r"lacks joints \['pole'\]"),
    (lambda m: (setattr(m, 'name', ['cart']), setattr(m, 'position', [0.0]),
                setattr(m, 'velocity', [0.0])), 'lacks joints'),
])
def test_bad_states_raise_a_readable_error(edit, reason):
    msg = c.state_to_msg(CARTPOLE, np.zeros(4), 0)
    edit(msg)
    with pytest.raises(layout.MessageError, match=reason):
        layout.state_from_msg(CARTPOLE, msg)


def test_command_and_covariance_round_trip():
    u = np.array([1.25])
    assert layout.command_from_msg(CARTPOLE, c.command_to_msg(CARTPOLE, u, 7))[0] == 1.25
    bad = c.command_to_msg(CARTPOLE, np.array([np.inf]), 7)
    with pytest.raises(layout.MessageError):
        layout.command_from_msg(CARTPOLE, bad)
    cov = np.array([[2.0, 0.5], [0.5, 1.0]])
    msg = c.covariance_to_msg(cov)
    assert [d.label for d in msg.layout.dim] == ['rows', 'cols']
    np.testing.assert_array_equal(layout.covariance_from_msg(msg), cov)


def test_plan_is_decimated_with_correct_times():
    states = np.arange(501 * 4, dtype=float).reshape(501, 4)
    inputs = np.ones((500, 1))
    msg = c.plan_to_msg(CARTPOLE, states, inputs, 0, max_points=101)
    assert len(msg.points) == 101
    p = msg.points[10]
    assert p.time_from_start.nanosec == 10 * 5 * 4_000_000 % 1_000_000_000
    assert list(p.positions) == list(states[50, :2]) and list(p.effort) == [1.0, 0.0]
    assert list(msg.points[-1].velocities) == list(states[500, 2:])
    assert len(c.plan_to_msg(CARTPOLE, states, inputs, 0).points) == 501


def test_reused_plan_points_carry_the_new_plan():
    states = np.arange(501 * 4, dtype=float).reshape(501, 4)
    inputs = np.ones((500, 1))
    pool = {}
    first = c.plan_to_msg(CARTPOLE, states, inputs, 0, max_points=101, reuse=pool)
    fresh = c.plan_to_msg(CARTPOLE, -states, 2 * inputs, 0, max_points=101)
    second = c.plan_to_msg(CARTPOLE, -states, 2 * inputs, 0, max_points=101, reuse=pool)
    assert second.points[3] is first.points[3] and len(pool) == 101
    assert second == fresh


def test_diagnostics_values_are_strings():
    msg = c.diagnostics_to_msg('i2c_planner', 'hw', 'WARN', 'late', {'a': True, 'b': 1.5}, 0)
    status = msg.status[0]
    assert status.level == c.LEVELS['WARN']
    assert {kv.key: kv.value for kv in status.values} == {'a': 'true', 'b': '1.5'}


def test_a_robot_joint_state_with_other_joints_in_any_order_and_renamed_joints():
    msg = c.state_to_msg(CARTPOLE, np.zeros(4), 0)
    msg.name = ['wrist', 'pole', 'elbow', 'cart']
    msg.position, msg.velocity = [9.0, 3.0, 8.0, 0.1], [7.0, 0.5, 6.0, -0.2]
    np.testing.assert_array_equal(layout.state_from_msg(CARTPOLE, msg), [0.1, 3.0, -0.2, 0.5])
    msg.name = ['wrist', 'hinge', 'elbow', 'slider']
    joints = ['slider', 'hinge']
    np.testing.assert_array_equal(layout.state_from_msg(CARTPOLE, msg, joints),
                                  [0.1, 3.0, -0.2, 0.5])
    assert layout.command_joints(CARTPOLE, joints) == ['slider']
    with pytest.raises(layout.MessageError, match="lacks joints"):
        layout.state_from_msg(CARTPOLE, msg)


def test_every_command_format_reads_back():
    u = np.array([1.25])
    array = c.command_to_array(u)
    assert list(array.data) == [1.25] and not array.layout.dim
    assert layout.command_from_msg(CARTPOLE, array)[0] == 1.25
    traj = c.command_to_trajectory(['cart'], [u, u + 1], 5, 0.5, [[0.1], [0.2]], [[0.0], [1.0]])
    assert [p.time_from_start.nanosec for p in traj.points] == [0, 500_000_000]
    assert layout.command_from_msg(CARTPOLE, traj)[0] == 1.25
    renamed = c.command_to_msg(CARTPOLE, u, 7, ['slider'])
    assert layout.command_from_msg(CARTPOLE, renamed, ['slider', 'hinge'])[0] == 1.25
    with pytest.raises(layout.MessageError, match='expected'):
        layout.command_from_msg(CARTPOLE, renamed)
    traj.points = []
    with pytest.raises(layout.MessageError, match='no points'):
        layout.command_from_msg(CARTPOLE, traj)
    with pytest.raises(layout.MessageError, match='2 efforts'):
        layout.command_from_msg(CARTPOLE, c.command_to_array(np.ones(2)))


def test_plan_markers_paths_and_ellipsoids():
    from visualization_msgs.msg import Marker

    from i2c_ros.ros import markers

    pendulum = tasks.pendulum()
    points = markers.visual_points(pendulum)
    means = np.stack([np.linspace(np.pi, 0.0, 41), np.zeros(41)], axis=1)
    covs = np.tile(np.diag([0.01, 0.1]), (41, 1, 1))
    msg = markers.plan_markers(points, means, covs, 10, 'world')
    kinds = [m.type for m in msg.markers[1:]]
    assert msg.markers[0].action == Marker.DELETEALL
    assert kinds.count(Marker.LINE_STRIP) == 1 and kinds.count(Marker.SPHERE) == 15
    path = msg.markers[1]
    assert path.header.frame_id == 'world' and len(path.points) == 41
    assert path.points[0].z == pytest.approx(-1.0) and path.points[-1].z == pytest.approx(1.0)
    sphere = msg.markers[2]  # at the bottom: sd of the tip 0.1 m along x, none along y, z
    assert sorted([sphere.scale.x, sphere.scale.y, sphere.scale.z]) == pytest.approx(
        [markers.MIN_SCALE, markers.MIN_SCALE, 0.4], abs=1e-6)
    q = sphere.pose.orientation
    assert q.x ** 2 + q.y ** 2 + q.z ** 2 + q.w ** 2 == pytest.approx(1.0)
    cart = markers.visual_points(CARTPOLE)(np.array([[1.0, 0.0, 0.0, 0.0]]))
    assert cart.shape == (1, 2, 3) and cart[0, 1, 2] > 0.5
    bad = markers.plan_markers(points, means * np.nan, covs, 10, 'world')
    assert len(bad.markers) == 1


GRIPPED = CARTPOLE.with_options(locked_joints=('finger_left', 'finger_right'),
                                locked_positions=(0.02, -0.01))
"""The cartpole with two joints held where they are (as a URDF task's planned_joints)."""


def test_a_state_carries_the_locked_joints_after_the_planned_ones():
    x = np.array([0.1, 3.0, -0.2, 0.5])
    msg = c.state_to_msg(GRIPPED, x, 0)
    assert list(msg.name) == ['cart', 'pole', 'finger_left', 'finger_right']
    assert list(msg.position) == [0.1, 3.0, 0.02, -0.01]
    assert list(msg.velocity) == [-0.2, 0.5, 0.0, 0.0] and not list(msg.effort)
    order = [2, 1, 3, 0]  # shuffled, as a robot's /joint_states may come
    msg.name = [msg.name[i] for i in order]
    msg.position, msg.velocity = ([msg.position[i] for i in order],
                                  [msg.velocity[i] for i in order])
    np.testing.assert_array_equal(layout.state_from_msg(GRIPPED, msg), x)
    assert list(c.state_to_msg(CARTPOLE, x, 0).name) == ['cart', 'pole']


def test_a_command_naming_a_locked_joint_is_refused_with_the_joints_to_send():
    u = np.array([1.25])
    assert layout.command_from_msg(GRIPPED, c.command_to_msg(GRIPPED, u, 7))[0] == 1.25
    both = c.command_to_msg(GRIPPED, np.array([1.25, 3.0]), 7, ['cart', 'finger_left'])
    traj = c.command_to_trajectory(['finger_right'], [u], 7, 0.05)
    for msg, named in ((both, "['finger_left']"), (traj, "['finger_right']")):
        with pytest.raises(layout.MessageError) as error:
            layout.command_from_msg(GRIPPED, msg)
        assert str(error.value) == (f'command names locked joints {named}, which are held at '
                                    "their positions; send efforts for ['cart'] only")
    with pytest.raises(layout.MessageError, match='2 efforts'):
        layout.command_from_msg(GRIPPED, c.command_to_array(np.ones(2)))


def _planner_default(name):
    return BY_NAME[name].default


def test_the_default_cartpole_policy_message_is_at_most_16_kib(solutions):
    """The planner's defaults (``policy_steps``, ``policy_dtype``) at the cartpole's 25 Hz."""
    config = yaml.safe_load((ROOT / 'config' / 'cartpole.yaml').read_text())
    rate = config['planner_node']['ros__parameters']['replan_rate']
    task, sol = solutions['cartpole']
    plan = Plan(sol, sol.policy.gated(True, 0.95), 1_700_000_000 * 10 ** 9, 4_000_000)
    steps = steps_to_send(_planner_default('policy_steps'), 1.0 / rate, task.dt)
    dtype = _planner_default('policy_dtype')
    assert (steps, dtype) == (44, 'float32')
    message = plan.message(steps, dtype)
    data = serialize(c.policy_to_msg(encode(message)))
    assert len(data) <= 16 * 1024, len(data)
    back = decode_msg(deserialize_message(data, Float64MultiArray))
    assert back.equals(message) and back.expert and back.steps == steps
    whole = serialize(c.policy_to_msg(encode(plan.message(0, 'float64'))))
    assert len(whole) > 16 * 1024  # the whole horizon (100 steps here, 500 shipped) is not
