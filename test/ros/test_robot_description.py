"""The robot from ``robot_description``: the latched topic and the parameter.

The URDF is example-robot-data's double pendulum with its joints renamed (``shoulder``,
``elbow``), so a node that used the packaged robot instead of the one it was given would
name the wrong joints.
"""
from __future__ import annotations

import sys
import time

import numpy as np
import pytest
from interface_helpers import start_planner, start_simulator, wait_log
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from i2c_ros.ros.qos import ROBOT_DESCRIPTION_QOS
from i2c_ros.wire import names

pytest.importorskip('pinocchio')

from i2c_ros.tasks.robots.description import urdf_text  # noqa: E402

JOINTS = ['shoulder', 'elbow']
TASK_ARGS = "task_args:='{horizon: 15, dt: 0.03, u_max: [0.5, 0.3], q0: [3.14159, 0.0]}'"


@pytest.fixture(scope='module')
def renamed_urdf() -> str:
    text = urdf_text('double_pendulum')
    for old, new in zip(('joint1', 'joint2'), JOINTS):
        text = text.replace(f'"{old}"', f'"{new}"')
    assert all(f'"{j}"' in text for j in JOINTS)
    return text


def _latched(ros, text: str):
    pub = ros.node.create_publisher(String, names.ROBOT_DESCRIPTION_TOPIC,
                                    ROBOT_DESCRIPTION_QOS)
    pub.publish(String(data=text))
    return pub


def test_both_nodes_take_the_robot_from_the_latched_topic(ros, processes, renamed_urdf):
    """Published once before the nodes start (latched); the loop runs on the given robot."""
    _latched(ros, renamed_urdf)
    commands: list[JointState] = []
    states: list[JointState] = []
    ros.node.create_subscription(JointState, names.COMMAND_TOPIC, commands.append, 50)
    ros.node.create_subscription(JointState, names.STATE_TOPIC, states.append, 50)
    planner = start_planner(processes, 'task:=urdf', TASK_ARGS, 'warmup_iterations:=20',
                            'iterations_per_replan:=2')
    wait_log(ros, processes, planner, 'ready')
    simulator = start_simulator(processes, 'task:=urdf', TASK_ARGS, "bag_path:=''",
                                'wait_for_planner:=true')
    assert ros.spin_until(lambda: len(commands) >= 20 or simulator.poll() is not None, 90.0), \
        processes.log(simulator)[-2000:] + processes.log(planner)[-2000:]
    assert simulator.poll() is None and states, processes.log(simulator)[-2000:]
    assert list(states[-1].name) == JOINTS
    assert list(commands[-1].name) == JOINTS
    assert np.all(np.isfinite(commands[-1].effort))
    assert np.all(np.abs(commands[-1].effort) <= np.array([0.5, 0.3]) + 1e-12)
    for proc in (planner, simulator):
        assert 'waiting up to 10 s for the URDF on /robot_description' in processes.log(proc)


def test_the_parameter_gives_the_robot_to_a_shipped_task(ros, processes, renamed_urdf,
                                                         tmp_path):
    """``robot_description`` in a params file (as a launch file passes it)."""
    import yaml

    params = tmp_path / 'planner.yaml'
    params.write_text(yaml.safe_dump({names.PLANNER_NODE: {'ros__parameters': {
        'task': 'double_pendulum', 'task_args': '{horizon: 15}',
        'robot_description': renamed_urdf, 'warmup_iterations': 20}}}))
    commands: list[JointState] = []
    ros.node.create_subscription(JointState, names.COMMAND_TOPIC, commands.append, 10)
    pub = ros.node.create_publisher(JointState, names.STATE_TOPIC, 10)
    planner = start_planner(processes, name=names.PLANNER_NODE, params_file=params)
    wait_log(ros, processes, planner, 'ready')
    state = JointState(name=JOINTS, position=[3.0, 0.1], velocity=[0.0, 0.0])
    end = time.monotonic() + 30.0
    while not commands and time.monotonic() < end:
        state.header.stamp = ros.node.get_clock().now().to_msg()
        pub.publish(state)
        ros.spin_for(0.05)
    assert commands, processes.log(planner)[-2000:]
    assert list(commands[0].name) == JOINTS
    assert 'waiting' not in processes.log(planner)


@pytest.mark.startup
def test_no_description_in_time_is_one_fatal_line(processes):
    proc = processes.start([sys.executable, '-m', 'i2c_ros.ros.planner_node', '--ros-args',
                            '-p', 'task:=urdf', '-p', 'robot_description_timeout:=0.5'],
                           'planner')
    assert proc.wait(timeout=60) == 1
    log = processes.log(proc)
    assert 'no URDF on /robot_description within 0.5 s' in log and 'Traceback' not in log, log
    assert sum('[FATAL]' in line for line in log.splitlines()) == 1, log


def test_the_robot_given_twice_is_refused(processes, renamed_urdf, tmp_path):
    import yaml

    params = tmp_path / 'planner.yaml'
    params.write_text(yaml.safe_dump({names.PLANNER_NODE: {'ros__parameters': {
        'task': 'urdf', 'task_args': '{robot: ur5}', 'robot_description': renamed_urdf}}}))
    proc = start_planner(processes, name=names.PLANNER_NODE, params_file=params)
    assert proc.wait(timeout=60) == 1
    log = processes.log(proc)
    assert 'the robot is given twice' in log and 'Traceback' not in log, log


@pytest.mark.parametrize(('task', 'args', 'expected'), [
    ('urdf', {}, True),
    ('urdf', {'urdf': '<robot/>'}, False),
    ('urdf', {'robot': 'ur5'}, False),
    ('urdf', {'mjcf': 'arm3.xml'}, False),
    ('ur5_reach', {}, False),
])
def test_only_a_urdf_task_without_a_robot_waits_for_the_topic(task, args, expected):
    from i2c_ros.ros.robot_description import needs_topic
    assert needs_topic(task, args) is expected
