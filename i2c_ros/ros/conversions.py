"""Messages to arrays and back: the only place that knows the wire layout.

State (``sensor_msgs/JointState``): the pendulum's joint ``pendulum`` carries
``[theta, theta_dot]`` as position and velocity; the cartpole's joints ``cart`` and
``pole`` carry ``[x, theta, x_dot, theta_dot]``. Commands are ``JointState`` with
``effort`` on the task's actuated joints; command covariance is a row-major
``std_msgs/Float64MultiArray`` with labelled dimensions.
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


class MessageError(ValueError):
    """A message that cannot be turned into a valid array (the reason is the text)."""


def stamp_to_ns(stamp: Time) -> int:
    """A ``builtin_interfaces/Time`` in integer nanoseconds."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def ns_to_stamp(ns: int) -> Time:
    """Integer nanoseconds as ``builtin_interfaces/Time``."""
    return Time(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def _joint_count(task: Task) -> int:
    return len(task.joint_names)


def state_from_msg(task: Task, msg: JointState) -> np.ndarray:
    """The state vector of ``task`` from a ``JointState``; raises :class:`MessageError`.

    Joints may come in any order and with extra joints absent; every task joint must have
    a position and a velocity, and every value must be finite.
    """
    names = list(msg.name)
    n = _joint_count(task)
    if len(msg.position) != len(names) or len(msg.velocity) != len(names):
        raise MessageError(
            f'state has {len(names)} names, {len(msg.position)} positions and '
            f'{len(msg.velocity)} velocities; they must match')
    unknown = [j for j in names if j not in task.joint_names]
    if unknown:
        raise MessageError(f'unknown joint names {unknown}; expected {list(task.joint_names)}')
    missing = [j for j in task.joint_names if j not in names]
    if missing:
        raise MessageError(f'state lacks joints {missing}')
    index = [names.index(j) for j in task.joint_names]
    pos = np.array([msg.position[i] for i in index], dtype=float)
    vel = np.array([msg.velocity[i] for i in index], dtype=float)
    x = np.concatenate([pos, vel])
    if x.shape != (task.nx,) or n * 2 != task.nx:
        raise MessageError(f'state has {x.size} values, the task needs {task.nx}')
    if not np.all(np.isfinite(x)):
        raise MessageError('state holds non-finite values')
    return x


def state_to_msg(task: Task, x: np.ndarray, stamp_ns: int) -> JointState:
    """A ``JointState`` for state ``x`` (positions then velocities of the task's joints)."""
    n = _joint_count(task)
    msg = JointState()
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.name = list(task.joint_names)
    msg.position = [float(v) for v in x[:n]]
    msg.velocity = [float(v) for v in x[n:]]
    return msg


def command_to_msg(task: Task, u: np.ndarray, stamp_ns: int) -> JointState:
    """A command ``JointState``: ``effort`` = ``u`` on the actuated joints."""
    msg = JointState()
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.name = list(task.actuated_joints)
    msg.effort = [float(v) for v in u]
    return msg


def command_from_msg(task: Task, msg: JointState) -> np.ndarray:
    """The input vector from a command ``JointState``; raises :class:`MessageError`."""
    names = list(msg.name)
    if len(msg.effort) != task.nu:
        raise MessageError(f'command has {len(msg.effort)} efforts, the task needs {task.nu}')
    if names and sorted(names) != sorted(task.actuated_joints):
        raise MessageError(f'command joints {names}; expected {list(task.actuated_joints)}')
    order = [names.index(j) for j in task.actuated_joints] if names else range(task.nu)
    u = np.array([msg.effort[i] for i in order], dtype=float)
    if not np.all(np.isfinite(u)):
        raise MessageError('command holds non-finite values')
    return u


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


def covariance_from_msg(msg: Float64MultiArray) -> np.ndarray:
    """The matrix of a message made by :func:`covariance_to_msg`."""
    rows, cols = (int(d.size) for d in msg.layout.dim[:2])
    return np.asarray(msg.data, dtype=float).reshape(rows, cols)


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
    n = _joint_count(task)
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
