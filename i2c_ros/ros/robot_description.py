"""The robot of a URDF task from ROS: ``robot_description`` as a parameter or a topic.

A ROS stack describes its robot in URDF: ``robot_state_publisher`` publishes the text on the
latched (transient-local) ``robot_description`` topic, and ``ros2_control`` reads the same.
Both nodes take it in one of three ways, checked in this order:

1. the ``robot_description`` parameter (the URDF text; ``-p robot_description:="$(xacro
   robot.urdf.xacro)"`` or a launch file's ``Command``), passed to the task factory as its
   ``urdf`` argument (``urdf``, ``ur5_reach``, ``double_pendulum`` and any plugin that takes
   ``urdf``);
2. ``urdf`` or ``robot`` in ``task_args``;
3. for ``task: urdf`` with neither, the ``robot_description`` topic (relative: a namespaced
   robot has its own; remap it like any topic), waited for at configure for at most
   ``robot_description_timeout`` seconds by a short-lived node of its own, so the waiting
   never holds up the node's executor.

:func:`joints_line` is how both nodes state the joints a task plans and those it locks.
The plant's model mismatch for robustness runs (``mass_scale``, ``damping_scale``: the
simulator's parameters) goes to the factory the same way, only when not 1.
"""
from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import String

from i2c_ros import tasks
from i2c_ros.ros.qos import ROBOT_DESCRIPTION_QOS
from i2c_ros.tasks.registry import parse_task_args
from i2c_ros.wire import names

URDF_ARGUMENT = 'urdf'
"""The task factories' keyword for URDF text (:func:`i2c_ros.tasks.robots.urdf_task`)."""


def task_arguments(task_args: str | Mapping[str, Any], description: str,
                   mismatch: Mapping[str, float] | None = None) -> dict[str, Any]:
    """``task_args`` with the ``robot_description`` text and the mismatch scales that are not 1.

    Raises ``ValueError`` when the robot is given twice.
    """
    args = parse_task_args(task_args)
    if description:
        given = sorted(k for k in (URDF_ARGUMENT, 'robot') if k in args)
        if given:
            raise ValueError(f'the robot is given twice: robot_description and task_args '
                             f'{", ".join(given)}; keep one')
        args[URDF_ARGUMENT] = description
    for name, value in (mismatch or {}).items():
        if float(value) != 1.0:
            args[name] = float(value)
    return args


def needs_topic(task: str, args: Mapping[str, Any]) -> bool:
    """Whether ``task`` gets its robot from the topic: ``urdf`` without a robot argument."""
    return task == 'urdf' and not any(args.get(name) for name in (URDF_ARGUMENT, 'robot', 'mjcf'))


def wait_for_description(owner: Node, timeout_s: float) -> str:
    """The first ``robot_description`` message in ``owner``'s namespace, within ``timeout_s``.

    Raises ``ValueError`` (one line) when none arrives in time.
    """
    waiter = Node(f'{owner.get_name()}_robot_description', namespace=owner.get_namespace(),
                  context=owner.context, start_parameter_services=False,
                  enable_rosout=False)
    received: list[str] = []

    def take(msg: String) -> None:
        received.append(str(msg.data))

    on_message: Any = take
    waiter.create_subscription(String, names.ROBOT_DESCRIPTION_TOPIC, on_message,
                               ROBOT_DESCRIPTION_QOS)
    executor = SingleThreadedExecutor(context=owner.context)
    executor.add_node(waiter)
    topic = waiter.resolve_topic_name(names.ROBOT_DESCRIPTION_TOPIC)
    owner.get_logger().info(f'waiting up to {timeout_s:g} s for the URDF on {topic}')
    try:
        end = time.monotonic() + timeout_s
        while not received and rclpy.ok(context=owner.context) and time.monotonic() < end:
            executor.spin_once(timeout_sec=min(0.1, max(0.0, end - time.monotonic())))
    finally:
        executor.shutdown(timeout_sec=0.0)
        waiter.destroy_node()
    if not received:
        raise ValueError(f'no URDF on {topic} within {timeout_s:g} s (robot_description_'
                         'timeout); publish it (robot_state_publisher) or set the '
                         'robot_description parameter')
    return received[0]


def joints_line(task: tasks.Task) -> str:
    """``'planned j1, j2; locked j3 at 0.02'`` (``locked none``): the nodes' start-up lines."""
    locked = ', '.join(f'{j} at {p:g}' for j, p in
                       zip(task.locked_joints, task.locked_positions, strict=True))
    return f"planned {', '.join(task.joint_names) or 'none'}; locked {locked or 'none'}"


def make_task(owner: Node, task: str, task_args: str, description: str, timeout_s: float,
              mismatch: Mapping[str, float] | None = None) -> tasks.Task:
    """The task ``owner`` runs, with its robot from the parameter, task_args or the topic."""
    args = task_arguments(task_args, description, mismatch)
    if needs_topic(task, args):
        args[URDF_ARGUMENT] = wait_for_description(owner, timeout_s)
    return tasks.make(task, args)


__all__ = ['URDF_ARGUMENT', 'joints_line', 'make_task', 'needs_topic', 'task_arguments',
           'wait_for_description']
