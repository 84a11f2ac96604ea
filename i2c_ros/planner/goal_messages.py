"""Goals from their messages: ``geometry_msgs/PoseStamped`` and ``sensor_msgs/JointState``.

The readers take any object with the message's fields (an rclpy message, an ``mcap_ros2``
or ``rosbags`` decoded one), so the planner node and the bag analysis share them, as
:mod:`i2c_ros.wire.decode` does for states and commands. A quaternion of all zeros means
no orientation (``PoseStamped``'s default). What the goal means for a task, and whether
the task takes it, is :func:`~i2c_ros.planner.goals.check_goal`'s.
"""
from __future__ import annotations

from typing import Any

from i2c_ros.planner.goals import Goal, GoalError, joints_goal, pose_goal


def goal_from_pose(msg: Any) -> Goal:
    """The pose goal of a ``PoseStamped`` (its ``header.frame_id`` kept for the check)."""
    try:
        p, q = msg.pose.position, msg.pose.orientation
        position = [float(p.x), float(p.y), float(p.z)]
        quaternion = [float(q.x), float(q.y), float(q.z), float(q.w)]
        frame_id = str(msg.header.frame_id)
    except (AttributeError, TypeError, ValueError) as error:
        raise GoalError(f'not a PoseStamped goal ({error})') from None
    orientation = None if not any(quaternion) else quaternion
    return pose_goal(position, orientation, frame_id)


def goal_from_joints(msg: Any) -> Goal:
    """The joints goal of a ``JointState``: positions by name, velocities where given."""
    names = [str(n) for n in msg.name]
    positions, velocities = list(msg.position), list(msg.velocity)
    if len(positions) != len(names):
        raise GoalError(f'joints goal has {len(names)} names and {len(positions)} positions; '
                        'they must match')
    if velocities and len(velocities) != len(names):
        raise GoalError(f'joints goal has {len(names)} names and {len(velocities)} '
                        'velocities; give none or one per name')
    if len(set(names)) != len(names):
        raise GoalError(f'joints goal names a joint twice: {names}')
    return joints_goal(dict(zip(names, positions)),
                       dict(zip(names, velocities)) if velocities else None)


__all__ = ['goal_from_joints', 'goal_from_pose']
