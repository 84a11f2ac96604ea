"""The closed-loop demo on a ROS 2 install: ``ros2 launch i2c_ros demo.launch.py task:=pendulum``.

Equivalent to ``i2c-ros demo``: ``planner_node`` and ``simulator_node`` with the shipped
parameter file of the task; the simulator waits for the planner before it steps and
records ``bags/<task>-<UTC>.mcap`` (``bag_path:=...`` to change it). Stop with Ctrl-C; both
nodes finalise on SIGINT. Summarise the bag afterwards with ``i2c-ros analyze BAG``.

``namespace:=/robot1`` runs the pair under a namespace (every topic but ``/diagnostics``
and ``/clock`` is relative); ``sim_time:=true`` lets the simulator publish ``/clock`` and
both nodes use it, with ``time_scale:=4.0`` four times faster than real time;
``command_format:=float64_array`` (or ``joint_trajectory``) switches the command message
of both; ``control_source:=policy`` has the simulator execute the planner's ``policy``
topic at every step instead of holding its commands. The parameter files are read here and
handed over as values, so that they apply under any namespace.
"""
import os

import yaml
from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def _nodes(context, *args, **kwargs):
    def arg(name):
        return LaunchConfiguration(name).perform(context)

    task = arg('task')
    path = os.path.join(get_package_share_directory('i2c_ros'), 'config', f'{task}.yaml')
    with open(path) as f:
        config = yaml.safe_load(f)
    planner = dict(config['planner_node']['ros__parameters'])
    simulator = dict(config['simulator_node']['ros__parameters'], wait_for_planner=True)
    sim_time = arg('sim_time').lower() in ('1', 'true', 'yes')
    fmt = arg('command_format')
    planner.update(use_sim_time=sim_time, command_format=fmt)
    simulator.update(publish_clock=sim_time, time_scale=float(arg('time_scale')),
                     command_format=fmt, control_source=arg('control_source'))
    if arg('bag_path'):
        simulator['bag_path'] = arg('bag_path')
    ns = arg('namespace')
    return [
        Node(package='i2c_ros', executable='planner_node', name='planner_node', namespace=ns,
             parameters=[planner], output='screen'),
        Node(package='i2c_ros', executable='simulator_node', name='simulator_node',
             namespace=ns, parameters=[simulator], output='screen'),
    ]


def generate_launch_description():
    """The launch arguments (task, bag_path, namespace, sim_time, ...) and the two nodes."""
    return LaunchDescription([
        DeclareLaunchArgument('task', default_value='pendulum',
                              description='pendulum or cartpole'),
        DeclareLaunchArgument('bag_path', default_value='',
                              description='MCAP file; empty: bags/<task>-<UTC time>.mcap'),
        DeclareLaunchArgument('namespace', default_value='',
                              description='namespace of both nodes, e.g. /robot1'),
        DeclareLaunchArgument('sim_time', default_value='false',
                              description='the simulator publishes /clock, both use it'),
        DeclareLaunchArgument('time_scale', default_value='1.0',
                              description='plant seconds per wall second'),
        DeclareLaunchArgument('command_format', default_value='joint_state',
                              description='joint_state, float64_array or joint_trajectory'),
        DeclareLaunchArgument('control_source', default_value='command',
                              description="the simulator's input: command or policy"),
        OpaqueFunction(function=_nodes),
    ])
