"""planner_node on a robot stack: lifecycle, QoS, joint mapping, markers.

The test drives its own noiseless pendulum from the planner's commands.
"""
from __future__ import annotations

import time

import numpy as np
import pytest
from interface_helpers import Lifecycle, PendulumDriver, start_planner, wait_log
from lifecycle_msgs.msg import Transition
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState
from visualization_msgs.msg import Marker, MarkerArray

pytestmark = pytest.mark.ros
FAST = ('warmup_iterations:=40', 'state_timeout:=0.4')


def _efforts(commands: list[JointState]) -> np.ndarray:
    return np.array([c.effort[0] for c in commands])


@pytest.mark.parametrize('output', ['zero', 'hold'])
def test_lifecycle_transitions_and_the_safe_output(ros, processes, output):
    proc = start_planner(processes, *FAST, 'autostart:=false', f'inactive_output:={output}')
    life = Lifecycle(ros, '/planner_node')
    driver = PendulumDriver(ros)
    assert life.wait(), processes.log(proc)
    assert life.state() == 'unconfigured'
    assert life.transition(Transition.TRANSITION_ACTIVATE) is False  # not from unconfigured

    assert life.transition(Transition.TRANSITION_CONFIGURE)
    assert life.state() == 'inactive' and 'warm-up' in processes.log(proc)
    assert ros.spin_until(lambda: driver.pub.get_subscription_count() > 0, 10.0)
    x = driver.drive(0.5)
    assert not driver.commands, 'an inactive planner commanded'

    assert life.transition(Transition.TRANSITION_ACTIVATE)
    assert life.state() == 'active'
    x = driver.drive(1.5, x)
    assert len(driver.commands) > 15 and np.any(_efforts(driver.commands) != 0.0)
    last_active = driver.commands[-1].effort[0]

    assert life.transition(Transition.TRANSITION_DEACTIVATE)
    assert life.state() == 'inactive'
    ros.spin_for(0.3)
    safe = driver.commands[-1]
    expected = 0.0 if output == 'zero' else pytest.approx(last_active, abs=0.5)
    assert safe.effort[0] == expected
    count = len(driver.commands)
    x = driver.drive(0.8, x)
    assert len(driver.commands) == count, 'commands after deactivate'

    assert life.transition(Transition.TRANSITION_ACTIVATE)
    restarted = len(driver.commands)
    x = driver.drive(1.0, x)
    assert len(driver.commands) - restarted > 10
    assert np.all(np.isfinite(_efforts(driver.commands)))

    assert life.transition(Transition.TRANSITION_DEACTIVATE)
    assert life.transition(Transition.TRANSITION_CLEANUP)
    assert life.state() == 'unconfigured'
    assert ros.spin_until(lambda: driver.pub.get_subscription_count() == 0, 10.0)
    assert life.transition(Transition.TRANSITION_CONFIGURE)
    assert life.transition(Transition.TRANSITION_ACTIVATE)
    assert ros.spin_until(lambda: driver.pub.get_subscription_count() > 0, 10.0)
    count = len(driver.commands)
    driver.drive(0.5)
    assert len(driver.commands) > count

    assert life.transition(Transition.TRANSITION_ACTIVE_SHUTDOWN)
    assert proc.wait(timeout=20) == 0
    log = processes.log(proc)
    assert 'Traceback' not in log and 'deactivated' in log


def test_a_best_effort_state_publisher_is_answered_and_qos_overrides_apply(ros, processes):
    proc = start_planner(processes, *FAST)
    wait_log(ros, processes, proc, 'ready')
    sensor = PendulumDriver(ros, qos=qos_profile_sensor_data)
    assert ros.spin_until(lambda: sensor.pub.get_subscription_count() > 0, 20.0)
    sensor.drive(1.0)
    assert len(sensor.commands) > 10
    assert processes.stop(proc) == 0

    # A reliable state subscription, by the standard parameter: best effort no longer matches.
    strict = start_planner(processes, *FAST,
                           'qos_overrides./state.subscription.reliability:=reliable',
                           'qos_overrides./command.publisher.depth:=3', name='strict')
    wait_log(ros, processes, strict, 'ready')
    ros.spin_for(1.0)
    assert sensor.pub.get_subscription_count() == 0
    params = AsyncParameterClient(ros.node, '/planner_node')
    assert params.wait_for_services(timeout_sec=10.0)
    future = params.get_parameters(['qos_overrides./command.publisher.depth',
                                    'qos_overrides./state.subscription.reliability',
                                    'qos_overrides./plan.publisher.reliability'])
    assert ros.spin_until(future.done, 10.0)
    values = [v.integer_value or v.string_value for v in future.result().values]
    assert values == [3, 'reliable', 'reliable']
    before = len(sensor.commands)
    sensor.drive(0.5)
    assert len(sensor.commands) == before
    reliable = PendulumDriver(ros, qos=10)
    assert ros.spin_until(lambda: reliable.pub.get_subscription_count() > 0, 20.0)
    reliable.drive(1.0)
    assert len(reliable.commands) > 10
    assert processes.stop(strict) == 0


def test_joint_states_with_other_joints_in_any_order_are_read_by_name(ros, processes):
    proc = start_planner(processes, *FAST, 'joint_names:=[hinge]',
                         remaps=('state:=/joint_states',))
    wait_log(ros, processes, proc, 'ready')
    driver = PendulumDriver(ros, state_topic='/joint_states')
    assert ros.spin_until(lambda: driver.pub.get_subscription_count() > 0, 20.0)

    def robot(msg: JointState) -> None:  # a robot's /joint_states: more joints, other order
        theta, omega = msg.position[0], msg.velocity[0]
        msg.name = ['shoulder', 'hinge', 'elbow']
        msg.position, msg.velocity = [0.3, theta, -1.0], [0.0, omega, 2.0]
        msg.effort = [0.0, 0.0, 0.0]

    x = driver.drive(3.0, edit=robot)
    assert len(driver.commands) > 40
    assert {tuple(c.name) for c in driver.commands} == {('hinge',)}
    efforts = _efforts(driver.commands)
    assert np.all(np.abs(efforts) <= 2.0) and np.mean(np.abs(efforts)) > 0.5  # pumping

    def missing(msg: JointState) -> None:
        robot(msg)
        msg.name = ['shoulder', 'pendulum', 'elbow']

    count = len(driver.commands)
    driver.drive(0.5, x, edit=missing)
    late = driver.commands[count + 1:]  # beyond the one in flight: the timeout's zeros
    assert all(c.effort[0] == 0.0 for c in late)
    log = processes.log(proc)
    assert "state lacks joints ['hinge']" in log and 'Traceback' not in log
    assert proc.poll() is None
    assert processes.stop(proc) == 0


def test_plan_markers_show_the_path_and_covariance_ellipses(ros, processes):
    proc = start_planner(processes, *FAST, 'frame_id:=odom')
    wait_log(ros, processes, proc, 'ready')
    arrays: list[MarkerArray] = []
    ros.node.create_subscription(MarkerArray, 'plan_markers', arrays.append, 5)
    driver = PendulumDriver(ros)
    assert ros.spin_until(lambda: driver.pub.get_subscription_count() > 0, 20.0)
    driver.drive(1.0)
    assert ros.spin_until(lambda: len(arrays) > 3, 5.0)
    markers = arrays[-1].markers
    assert markers[0].action == Marker.DELETEALL
    paths = [m for m in markers if m.type == Marker.LINE_STRIP]
    spheres = [m for m in markers if m.type == Marker.SPHERE]
    assert len(paths) == 1 and len(paths[0].points) == 101  # horizon 100 of the pendulum
    assert 10 <= len(spheres) <= 25
    assert {m.header.frame_id for m in markers[1:]} == {'odom'}
    radius = [np.hypot(p.x, p.z) for p in paths[0].points]
    assert np.allclose(radius, 1.0, atol=1e-6)  # the tip of a 1 m pendulum
    assert all(min(m.scale.x, m.scale.y, m.scale.z) > 0 for m in spheres)
    assert time.monotonic() > 0 and processes.stop(proc) == 0
