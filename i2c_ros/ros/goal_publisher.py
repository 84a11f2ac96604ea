"""Goals sent to the planner from another process: ``i2c-ros demo --goals``.

:func:`goal_to_msg` turns a :class:`~i2c_ros.planner.goals.Goal` into the message of its
topic, the inverse of :mod:`i2c_ros.planner.goal_messages`: a pose goal into a
``geometry_msgs/PoseStamped`` on ``goal_pose`` (no orientation: the all-zero quaternion),
a joints goal into a ``sensor_msgs/JointState`` on ``goal_joints`` (positions by name, and
velocities when given). :class:`GoalPublisher` publishes them from a node of its own on
its own rclpy context (:class:`~i2c_ros.ros.replay.endpoint.RosEndpoint`: the private
domain of the demo's nodes, localhost only), reliable and volatile as every publisher here
(:mod:`i2c_ros.ros.qos`), so that the planner and the simulator's recorder both match it.
"""
from __future__ import annotations

import time

from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import JointState

from i2c_ros.planner.goals import Goal
from i2c_ros.ros.conversions import ns_to_stamp
from i2c_ros.ros.qos import reliable
from i2c_ros.ros.replay.endpoint import RosEndpoint
from i2c_ros.wire import names

GOAL_PUBLISHER_QOS = reliable(10)
"""The goal publishers: reliable, volatile (every subscriber matches), a few deep."""
NODE_NAME = 'i2c_ros_goals'


def goal_to_msg(goal: Goal, stamp_ns: int) -> PoseStamped | JointState:
    """The message of ``goal`` (module docstring), stamped ``stamp_ns``."""
    if goal.kind == 'pose':
        msg = PoseStamped()
        msg.header.stamp, msg.header.frame_id = ns_to_stamp(stamp_ns), goal.frame_id
        p = [0.0, 0.0, 0.0] if goal.position is None else [float(v) for v in goal.position]
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = p
        q = [0.0] * 4 if goal.orientation is None else [float(v) for v in goal.orientation]
        o = msg.pose.orientation
        o.x, o.y, o.z, o.w = q
        return msg
    joints = JointState()
    joints.header.stamp = ns_to_stamp(stamp_ns)
    joints.name = [str(n) for n in goal.joints]
    joints.position = [float(v) for v in goal.joints.values()]
    if goal.velocities:
        joints.velocity = [float(goal.velocities.get(n, 0.0)) for n in goal.joints]
    return joints


def topic_of(goal: Goal) -> str:
    """The relative topic a goal goes to."""
    return names.GOAL_POSE_TOPIC if goal.kind == 'pose' else names.GOAL_JOINTS_TOPIC


class GoalPublisher:
    """Publish goals into the private graph ``domain_id`` (module docstring).

    ``namespace`` is that of the planner (``''``: the root).
    """

    def __init__(self, domain_id: int, namespace: str = '') -> None:
        self._endpoint = RosEndpoint(NODE_NAME, domain_id)
        node = self._endpoint.node
        prefix = '/' + namespace.strip('/') + '/' if namespace.strip('/') else ''
        self._publishers = {
            names.GOAL_POSE_TOPIC: node.create_publisher(
                PoseStamped, prefix + names.GOAL_POSE_TOPIC, GOAL_PUBLISHER_QOS),
            names.GOAL_JOINTS_TOPIC: node.create_publisher(
                JointState, prefix + names.GOAL_JOINTS_TOPIC, GOAL_PUBLISHER_QOS)}

    def matched(self, topic: str) -> int:
        """How many subscriptions the publisher of ``topic`` has matched."""
        return self._publishers[topic].get_subscription_count()

    def wait_matched(self, topics: set[str], count: int, timeout: float) -> bool:
        """Wait until each of ``topics`` has ``count`` subscriptions, for ``timeout`` s."""
        end = time.monotonic() + timeout
        while True:
            if all(self.matched(t) >= count for t in topics):
                return True
            if time.monotonic() >= end:
                return False
            time.sleep(0.02)

    def publish(self, goal: Goal) -> None:
        """Send ``goal`` on its topic, stamped with the node's clock."""
        now = self._endpoint.node.get_clock().now().nanoseconds
        self._publishers[topic_of(goal)].publish(goal_to_msg(goal, now))

    def close(self) -> None:
        """Destroy the node and its context."""
        self._endpoint.close()


__all__ = ['GOAL_PUBLISHER_QOS', 'GoalPublisher', 'goal_to_msg', 'topic_of']
