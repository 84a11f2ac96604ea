"""Arrays to ROS messages, in the wire layout that :mod:`i2c_ros.wire.decode` reads back.

State (``sensor_msgs/JointState``): positions then velocities of the task's joints, then
the locked joints (:attr:`~i2c_ros.tasks.Task.locked_joints`) at their locked positions
with zero velocity, as a position-controlled robot reports the joints it holds.
Commands are ``JointState`` with ``effort`` on the task's actuated joints, a
``Float64MultiArray`` of the efforts or a ``JointTrajectory`` (:func:`command_message`,
one of :data:`~i2c_ros.wire.decode.COMMAND_FORMATS`); command
covariance is a row-major ``std_msgs/Float64MultiArray`` with labelled dimensions; a plan
is a ``trajectory_msgs/JointTrajectory``; a policy a labelled ``Float64MultiArray``
(:mod:`i2c_ros.wire.policy_message`); a status is a ``diagnostic_msgs/DiagnosticArray``.
The layout itself is described in :mod:`i2c_ros.wire.decode`; this module needs the ROS message
packages.
"""
from __future__ import annotations

from array import array
from collections.abc import Mapping, Sequence

import numpy as np
from builtin_interfaces.msg import Duration, Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from i2c_ros.tasks import Task
from i2c_ros.wire.policy_message import Encoded


def ns_to_stamp(ns: int) -> Time:
    """Integer nanoseconds as ``builtin_interfaces/Time``."""
    return Time(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def state_to_msg(task: Task, x: np.ndarray, stamp_ns: int) -> JointState:
    """A ``JointState`` of the whole robot in state ``x``.

    The task's joints first (positions and velocities from ``x``), then its locked joints
    at :attr:`~i2c_ros.tasks.Task.locked_positions` with zero velocity: a consumer such
    as ``robot_state_publisher`` needs every joint, and a reader by name
    (:func:`~i2c_ros.wire.decode.state_from_msg`) skips the locked ones. ``effort`` stays
    empty (the state carries no efforts).
    """
    n = len(task.joint_names)
    msg = JointState()
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.name = [*task.joint_names, *task.locked_joints]
    msg.position = [float(v) for v in x[:n]] + [float(v) for v in task.locked_positions]
    msg.velocity = [float(v) for v in x[n:]] + [0.0] * len(task.locked_joints)
    return msg


def command_to_msg(task: Task, u: np.ndarray, stamp_ns: int,
                   names: Sequence[str] | None = None) -> JointState:
    """A command ``JointState``: ``effort`` = ``u`` on the actuated joints (``names``)."""
    msg = JointState()
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.name = list(task.actuated_joints if names is None else names)
    msg.effort = [float(v) for v in u]
    return msg


def command_to_array(u: np.ndarray) -> Float64MultiArray:
    """The efforts ``u`` as a ``Float64MultiArray``.

    No layout: a plain vector, as ``effort_controllers/JointGroupEffortController`` reads it.
    """
    msg = Float64MultiArray()
    msg.data = [float(v) for v in u]
    return msg


def command_to_trajectory(names: Sequence[str], efforts: Sequence[np.ndarray], stamp_ns: int,
                          dt: float, positions: Sequence[np.ndarray] | None = None,
                          velocities: Sequence[np.ndarray] | None = None) -> JointTrajectory:
    """A command ``JointTrajectory`` of the joints ``names``.

    Point ``k`` is at ``k dt`` with ``efforts[k]`` and, when given, the expected
    ``positions[k]`` and ``velocities[k]``.
    """
    msg = JointTrajectory()
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.joint_names = list(names)
    dt_ns = int(round(dt * 1e9))
    points = []
    for k, effort in enumerate(efforts):
        p = JointTrajectoryPoint()
        p.effort = [float(v) for v in effort]
        if positions is not None:
            p.positions = [float(v) for v in positions[k]]
        if velocities is not None:
            p.velocities = [float(v) for v in velocities[k]]
        ns = k * dt_ns
        p.time_from_start = Duration(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
        points.append(p)
    msg.points = points
    return msg


COMMAND_TYPES: dict[str, type] = {'joint_state': JointState,
                                  'float64_array': Float64MultiArray,
                                  'joint_trajectory': JointTrajectory}
"""The message class of each command format (:data:`~i2c_ros.wire.decode.COMMAND_FORMATS`)."""


def covariance_to_msg(cov: np.ndarray) -> Float64MultiArray:
    """A square matrix as a row-major ``Float64MultiArray`` with ``rows``/``cols`` labels."""
    cov = np.asarray(cov, dtype=float)
    rows, cols = cov.shape
    msg = Float64MultiArray()
    msg.layout.dim = [
        MultiArrayDimension(label='rows', size=rows, stride=rows * cols),
        MultiArrayDimension(label='cols', size=cols, stride=cols),
    ]
    msg.data = [float(v) for v in cov.ravel()]
    return msg


def policy_to_msg(encoded: Encoded) -> Float64MultiArray:
    """The ``policy`` message of :func:`i2c_ros.wire.policy_message.encode`'s data.

    The data goes in as ``array('d')`` (one copy of the bytes, the message's fast path).
    """
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=d.label, size=d.size, stride=d.stride)
                      for d in encoded.dim]
    msg.layout.data_offset = encoded.data_offset
    msg.data = array('d', encoded.data.tobytes())
    return msg


def plan_to_msg(task: Task, states: np.ndarray, inputs: np.ndarray, stamp_ns: int,
                frame_id: str = '', max_points: int = 0,
                reuse: dict[int, JointTrajectoryPoint] | None = None) -> JointTrajectory:
    """The planned posterior means as a ``JointTrajectory``.

    Point ``t`` holds state ``t`` (positions, velocities) and, for ``t < H``, the input
    ``t`` as ``effort`` on the actuated joints' entries (others zero);
    ``time_from_start = t * dt``. With ``max_points > 0`` only every ``k``-th step is sent,
    ``k = ceil((H + 1) / max_points)`` (the last state always). Arrays go in as
    ``array('d')``, the messages' fast path. With ``reuse`` the point of step ``t`` is
    ``reuse[t]``, made on first use with its ``time_from_start`` and afterwards only
    given new arrays: building the points is most of the cost. A pool belongs to one
    task (one ``dt``), and each call overwrites the points of the messages it returned
    before; the planner publishes (which copies) each plan before it builds the next.
    """
    n = len(task.joint_names)
    msg = JointTrajectory()
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.header.frame_id = frame_id
    msg.joint_names = list(task.joint_names)
    states = np.asarray(states, dtype=float)
    effort = np.zeros((len(inputs), n))
    for i, j in enumerate(task.actuated_joints):
        if j in task.joint_names:
            effort[:, task.joint_names.index(j)] = np.asarray(inputs)[:, i]
    dt_ns = int(round(task.dt * 1e9))
    steps = states.shape[0]
    stride = -(-steps // max_points) if max_points > 0 else 1
    points = []
    pool = {} if reuse is None else reuse
    for t in sorted({*range(0, steps, stride), steps - 1}):
        p = pool.get(t)
        if p is None:
            p = pool[t] = JointTrajectoryPoint()
            ns = t * dt_ns
            p.time_from_start = Duration(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
        p.positions = array('d', states[t, :n].tobytes())
        p.velocities = array('d', states[t, n:].tobytes())
        p.effort = array('d', effort[t].tobytes() if t < len(effort) else b'')
        points.append(p)
    msg.points = points
    return msg


LEVELS = {'OK': DiagnosticStatus.OK, 'WARN': DiagnosticStatus.WARN,
          'ERROR': DiagnosticStatus.ERROR, 'STALE': DiagnosticStatus.STALE}


def diagnostics_to_msg(name: str, hardware_id: str, level: str, message: str,
                       values: Mapping[str, object], stamp_ns: int) -> DiagnosticArray:
    """One ``DiagnosticStatus`` in a ``DiagnosticArray``; values become ``KeyValue`` strings."""
    status = DiagnosticStatus(level=LEVELS[level], name=name, message=message,
                              hardware_id=hardware_id)
    status.values = [KeyValue(key=k, value=_format(v)) for k, v in values.items()]
    msg = DiagnosticArray()
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.status = [status]
    return msg


def _format(value: object) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, Sequence) and not isinstance(value, str):
        return ','.join(_format(v) for v in value)
    return str(value)
