"""QoS profiles of the i2c_ros topics, shared by the simulator, the planner, recording and replay.

Publishers are reliable and volatile, so that every subscriber matches them (a
best-effort subscriber also matches a reliable publisher; the reverse does not hold). The
planner's state subscription is best effort (:data:`STATE_SUBSCRIPTION_QOS`, the
sensor-data profile's reliability): it answers a robot's best-effort ``/joint_states`` as
well as the simulator's reliable ``state``, and a late state is worth nothing anyway. So is
the simulator's ``command`` subscription (:data:`PLANT_COMMAND_QOS`, keep last 1):
the plant holds the newest command, and on a lossy link a reliable reader would wait for
the retransmission of a lost, older one before handing over the newer ones behind it. The
recorder keeps a deeper queue than control subscribers so that bursts are not dropped while
a chunk is being compressed.

The history, depth and reliability of the topics in :data:`OVERRIDABLE` can be overridden
by the standard parameters ``qos_overrides.<topic>.<publisher|subscription>.<policy>``
(read-only, read at start-up; ``<topic>`` fully qualified): rclpy's
``QoSOverridingOptions`` on a node's own entities, and :func:`declare_overrides` for the
entities of the planner's control node, whose parameters live on ``planner_node``. The QoS
of ``/diagnostics`` is fixed (:data:`DIAGNOSTICS_QOS`, as ``diagnostic_updater`` publishes
and aggregators subscribe), as are the simulator's recording-only subscriptions
(:data:`RECORDER_QOS`) and the latched ``robot_description`` subscription.
"""
from __future__ import annotations

import copy
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.qos_overriding_options import QoSOverridingOptions

from i2c_ros.wire import names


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

STATE_SUBSCRIPTION_QOS = best_effort(5)
"""The planner's ``state`` subscription: best effort, so sensor-data publishers match."""

CLOCK_QOS = best_effort(1)
"""``/clock`` (``rosgraph_msgs/Clock``), as rclpy's ``TimeSource`` subscribes to it."""

COMMAND_QOS = reliable(10)
"""``command`` (``JointState`` effort) and ``command_covariance`` from the planner: reliable,
so that a ``ros2_control`` controller's reliable subscription matches."""

PLANT_COMMAND_QOS = best_effort(1)
"""The simulator's ``command`` subscription: best effort, keep last 1. The plant holds the
newest command; a lost one is not worth a retransmission that delays the ones after it
(a reliable reader hands samples over in order), and a command overtaken in the queue
would be replaced at once anyway. Matches the planner's reliable publisher."""

PLAN_QOS = reliable(5)
"""``plan`` (``trajectory_msgs/JointTrajectory``): large, published once per re-plan."""

DIAGNOSTICS_QOS = reliable(10)
"""``/diagnostics`` (``diagnostic_msgs/DiagnosticArray``), as ``diagnostic_updater`` uses."""

MARKERS_QOS = reliable(2)
"""``plan_markers`` (``visualization_msgs/MarkerArray``), once per re-plan when watched."""

ROBOT_DESCRIPTION_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                                   reliability=ReliabilityPolicy.RELIABLE,
                                   durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""``robot_description`` (``std_msgs/String``): latched, as robot_state_publisher offers it."""

POLICY_QOS = reliable(5)
"""``policy`` (``std_msgs/Float64MultiArray``, :mod:`i2c_ros.wire.policy_message`), once per
replan, published and subscribed (the simulator executes and records it): reliable, since a
large message sent best effort is lost whole with any one of its fragments; keep last 5, as
only the newest one is executed."""

GOAL_QOS = reliable(1)
"""The planner's ``goal_pose`` and ``goal_joints`` subscriptions: reliable, so a goal sent
once arrives; keep last 1, as a new goal replaces the one before."""

RECORDER_QOS = reliable(200)
"""Subscriptions that only record (raw bytes into the MCAP bag)."""

OVERRIDES = QoSOverridingOptions.with_default_policies()
"""History, depth and reliability of an entity, overridable by parameters."""

PUBLISHER, SUBSCRIPTION = 'publisher', 'subscription'

OVERRIDABLE: dict[str, tuple[tuple[str, str], ...]] = {
    names.PLANNER_NODE: ((names.STATE_TOPIC, SUBSCRIPTION), (names.COMMAND_TOPIC, PUBLISHER),
                         (names.COVARIANCE_TOPIC, PUBLISHER), (names.POLICY_TOPIC, PUBLISHER),
                         (names.PLAN_TOPIC, PUBLISHER), (names.MARKERS_TOPIC, PUBLISHER),
                         (names.GOAL_POSE_TOPIC, SUBSCRIPTION),
                         (names.GOAL_JOINTS_TOPIC, SUBSCRIPTION)),
    names.SIMULATOR_NODE: ((names.STATE_TOPIC, PUBLISHER), (names.CLOCK_TOPIC, PUBLISHER),
                           (names.COMMAND_TOPIC, SUBSCRIPTION),
                           (names.POLICY_TOPIC, SUBSCRIPTION)),
    names.EXECUTOR_NODE: ((names.STATE_TOPIC, SUBSCRIPTION), (names.COMMAND_TOPIC, PUBLISHER),
                          (names.POLICY_TOPIC, SUBSCRIPTION)),
}
"""Per node, the (topic, entity) pairs whose QoS takes ``qos_overrides.*`` parameters: those
the nodes create with :data:`OVERRIDES` or :func:`declare_overrides`, and no other (the
planner's ``state``, ``command`` and ``command_covariance`` belong to its control node and
are overridden through ``planner_node``; the simulator's ``/clock`` exists with
``publish_clock``)."""

_POLICIES = {'history': HistoryPolicy, 'reliability': ReliabilityPolicy}


def describe(qos: QoSProfile) -> str:
    """``qos`` in words, as the node reference shows it: ``reliable, keep last 10``."""
    history = f'keep last {qos.depth}' if qos.history == HistoryPolicy.KEEP_LAST \
        else qos.history.name.lower().replace('_', ' ')
    durability = ', transient local' if qos.durability == DurabilityPolicy.TRANSIENT_LOCAL \
        else ''
    return f"{qos.reliability.name.lower().replace('_', ' ')}, {history}{durability}"


def declare_overrides(node: Any, entity: str, topic: str, qos: QoSProfile) -> QoSProfile:
    """``qos`` with the overrides ``qos_overrides.<topic>.<entity>.<policy>`` of ``node``.

    Declares the three parameters of :data:`OVERRIDES` (read-only, default the value in
    ``qos``) on ``node`` as rclpy does for its own entities, for an entity of another node
    (``entity``: ``publisher`` or ``subscription``; ``topic`` fully qualified). A parameter
    declared before (a second configure) is read again. Raises ``ValueError`` for a value
    that names no policy.
    """
    result = copy.copy(qos)
    defaults: dict[str, object] = {'history': qos.history.name.lower(), 'depth': qos.depth,
                                   'reliability': qos.reliability.name.lower()}
    for policy, default in defaults.items():
        name = f'qos_overrides.{topic}.{entity}.{policy}'
        if node.has_parameter(name):
            value = node.get_parameter(name).value
        else:
            value = node.declare_parameter(name, default, ParameterDescriptor(
                description=f'{policy} for {entity} `{topic}`', read_only=True)).value
        if policy == 'depth':
            if not isinstance(value, int) or value < 1:
                raise ValueError(f'{name} must be an integer >= 1, got {value!r}')
            result.depth = value
            continue
        try:
            setattr(result, policy, _POLICIES[policy][str(value).upper()])
        except KeyError:
            raise ValueError(f'{name}: no {policy} policy {value!r}') from None
    return result


__all__ = ['CLOCK_QOS', 'COMMAND_QOS', 'PLANT_COMMAND_QOS', 'DIAGNOSTICS_QOS',
           'GOAL_QOS', 'MARKERS_QOS', 'OVERRIDABLE', 'OVERRIDES', 'PLAN_QOS', 'POLICY_QOS',
           'PUBLISHER', 'RECORDER_QOS', 'ROBOT_DESCRIPTION_QOS', 'STATE_QOS',
           'STATE_SUBSCRIPTION_QOS', 'SUBSCRIPTION', 'best_effort', 'declare_overrides',
           'describe', 'reliable']
