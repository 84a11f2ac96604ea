"""The closed-loop demo on a ROS 2 install: ``ros2 launch i2c_ros demo.launch.py task:=pendulum``.

Equivalent to ``i2c-ros demo``: ``planner_node`` and ``simulator_node`` with the shipped
parameter file of the task (``task:=`` any task with a ``config/<task>.yaml``;
``task_args:='{horizon: 80}'`` for its factory); the simulator waits for the planner
before it steps and records ``bags/<task>-<UTC>.mcap`` (``bag_path:=...`` to change it).
Stop with Ctrl-C; both nodes finalise on SIGINT. Summarise the bag afterwards with
``i2c-ros analyze BAG``.

``namespace:=/robot1`` runs the pair under a namespace (every topic but ``/diagnostics``
and ``/clock`` is relative); ``sim_time:=true`` lets the simulator publish ``/clock`` and
both nodes use it, with ``time_scale:=4.0`` four times faster than real time;
``command_format:=float64_array`` (or ``joint_trajectory``) switches the command message
of both; ``control_source:=policy`` has the simulator execute the planner's ``policy``
topic at every step instead of holding its commands.

The arguments and the nodes' parameters come from :mod:`i2c_ros.ros.bringup`, which
``i2c-ros demo`` and the reliability harness start the nodes with too; this file maps
them to ``DeclareLaunchArgument`` and ``launch_ros.actions.Node``.
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from i2c_ros.ros import bringup
from i2c_ros.ros.share import PACKAGE


def _nodes(context, *args, **kwargs):
    values = {a.name: LaunchConfiguration(a.name).perform(context) for a in bringup.arguments()}
    return [Node(package=PACKAGE, executable=spec.executable, name=spec.name,
                 namespace=spec.namespace, parameters=[dict(spec.parameters)], output='screen')
            for spec in bringup.launch_specs(values)]


def generate_launch_description():
    """The launch arguments of :func:`i2c_ros.ros.bringup.arguments` and the two nodes."""
    return LaunchDescription([
        *(DeclareLaunchArgument(a.name, default_value=a.default, description=a.description)
          for a in bringup.arguments()),
        OpaqueFunction(function=_nodes),
    ])
