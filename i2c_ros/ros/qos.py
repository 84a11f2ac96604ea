"""QoS profiles of the i2c_ros topics, shared by the simulator, the planner, recording and replay.

All topics are reliable and volatile, so that every publisher is compatible with every
subscriber (a best-effort subscriber also matches a reliable publisher; the reverse does
not hold). The recorder keeps a deeper queue than control subscribers so that bursts are
not dropped while a chunk is being compressed.
"""
from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy


def reliable(depth: int) -> QoSProfile:
    """A reliable, volatile, keep-last profile of ``depth`` messages."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def best_effort(depth: int) -> QoSProfile:
    """A best-effort, volatile, keep-last profile (matches every publisher; for listeners)."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE)


STATE_QOS = reliable(10)
"""``state`` (``sensor_msgs/JointState``), published by the simulator every step."""

COMMAND_QOS = reliable(10)
"""``command`` (``JointState`` effort) and ``command_covariance`` from the planner."""

PLAN_QOS = reliable(5)
"""``plan`` (``trajectory_msgs/JointTrajectory``): large, published once per re-plan."""

DIAGNOSTICS_QOS = reliable(10)
"""``/diagnostics`` (``diagnostic_msgs/DiagnosticArray``), as ``diagnostic_updater`` uses."""

RECORDER_QOS = reliable(200)
"""Subscriptions that only record (raw bytes into the MCAP bag)."""

__all__ = ['COMMAND_QOS', 'DIAGNOSTICS_QOS', 'PLAN_QOS', 'RECORDER_QOS', 'STATE_QOS',
           'best_effort', 'reliable']
