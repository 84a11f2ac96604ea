"""The closed-loop demo on a ROS 2 install: ``ros2 launch i2c_ros demo.launch.py task:=pendulum``.

Equivalent to ``i2c-ros demo``: ``planner_node`` and ``simulator_node`` with the shipped
parameter file of the task; the simulator waits for the planner before it steps and
records ``bags/<task>-<UTC>.mcap`` (``bag_path:=...`` to change it). Stop with Ctrl-C; both
nodes finalise on SIGINT. Summarise the bag afterwards with ``i2c-ros analyze BAG``.
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def _nodes(context, *args, **kwargs):
    task = LaunchConfiguration('task').perform(context)
    params = os.path.join(get_package_share_directory('i2c_ros'), 'config', f'{task}.yaml')
    sim_params = [params, {'wait_for_planner': True}]
    bag = LaunchConfiguration('bag_path').perform(context)
    if bag:
        sim_params.append({'bag_path': bag})
    return [
        Node(package='i2c_ros', executable='planner_node', name='planner_node',
             parameters=[params], output='screen'),
        Node(package='i2c_ros', executable='simulator_node', name='simulator_node',
             parameters=sim_params, output='screen'),
    ]


def generate_launch_description():
    """Launch arguments ``task`` (pendulum or cartpole) and ``bag_path``."""
    return LaunchDescription([
        DeclareLaunchArgument('task', default_value='pendulum',
                              description='pendulum or cartpole'),
        DeclareLaunchArgument('bag_path', default_value='',
                              description='MCAP file; empty: bags/<task>-<UTC time>.mcap'),
        OpaqueFunction(function=_nodes),
    ])
