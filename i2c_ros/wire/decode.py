"""The wire layout of the i2c_ros messages, read back into arrays without ROS.

State (``sensor_msgs/JointState``): the pendulum's joint ``pendulum`` carries
``[theta, theta_dot]`` as position and velocity; the cartpole's joints ``cart`` and
``pole`` carry ``[x, theta, x_dot, theta_dot]``. A state is read by joint name: other
joints (a robot's ``/joint_states``, the locked joints the simulator reports) may come
along in any order, and the task's joints may go by other names on the wire (``joints``).
Commands come in three formats
(:data:`COMMAND_FORMATS`): ``JointState`` with ``effort`` on the task's actuated joints
(never on a locked joint),
``std_msgs/Float64MultiArray`` holding the efforts in the actuated-joint order (as
``effort_controllers/JointGroupEffortController`` reads them) or a
``trajectory_msgs/JointTrajectory`` whose first point carries the efforts; command
covariance is a row-major
``std_msgs/Float64MultiArray`` with labelled dimensions ``rows`` and ``cols``; a plan is a
``trajectory_msgs/JointTrajectory`` whose points hold a state each.

The readers take any object with the message's fields: an rclpy message, an ``mcap_ros2``
or a ``rosbags`` decoded message alike, so the planner node and the bag tools share them.
:mod:`i2c_ros.ros.conversions` writes the same layout into ROS messages.
"""
from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from i2c_ros.tasks import Task

COMMAND_FORMATS = ('joint_state', 'float64_array', 'joint_trajectory')
"""The command message formats: ``sensor_msgs/JointState``, ``std_msgs/Float64MultiArray``,
``trajectory_msgs/JointTrajectory``."""


class MessageError(ValueError):
    """A message that cannot be turned into a valid array (the reason is the text)."""


def stamp_to_ns(stamp: Any) -> int:
    """A ``builtin_interfaces/Time`` (fields ``sec``, ``nanosec``) in integer nanoseconds."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def state_from_msg(task: Task, msg: Any, joints: Sequence[str] | None = None) -> np.ndarray:
    """The state vector of ``task`` from a ``JointState``; raises :class:`MessageError`.

    ``joints``: the wire names of the task's joints, in the task's order (default the
    task's own names). Joints may come in any order, other joints are ignored; every task
    joint must be there with a position and a velocity, and every value must be finite.
    """
    names = list(msg.name)
    wanted = list(task.joint_names if joints is None else joints)
    if len(msg.position) != len(names) or len(msg.velocity) != len(names):
        raise MessageError(
            f'state has {len(names)} names, {len(msg.position)} positions and '
            f'{len(msg.velocity)} velocities; they must match')
    where = {name: i for i, name in enumerate(names)}
    missing = [j for j in wanted if j not in where]
    if missing:
        raise MessageError(f'state lacks joints {missing} (it has {names})')
    index = [where[j] for j in wanted]
    pos = np.array([msg.position[i] for i in index], dtype=float)
    vel = np.array([msg.velocity[i] for i in index], dtype=float)
    x = np.concatenate([pos, vel])
    if x.shape != (task.nx,):
        raise MessageError(f'state has {x.size} values, the task needs {task.nx}')
    if not np.all(np.isfinite(x)):
        raise MessageError('state holds non-finite values')
    return x


def command_joints(task: Task, joints: Sequence[str] | None = None) -> list[str]:
    """The wire names of the actuated joints.

    ``joints``: the wire names of the task's joints, in the task's order; an actuated joint
    that is one of the task's joints goes by its wire name.
    """
    if joints is None:
        return list(task.actuated_joints)
    rename = dict(zip(task.joint_names, joints, strict=False))
    return [rename.get(j, j) for j in task.actuated_joints]


def command_from_msg(task: Task, msg: Any, joints: Sequence[str] | None = None) -> np.ndarray:
    """The input vector from a command in any of :data:`COMMAND_FORMATS`.

    The format is read from the message's fields: ``points`` (a ``JointTrajectory``: the
    first point's efforts), ``data`` (a ``Float64MultiArray``: the efforts in the
    actuated-joint order) or ``effort`` (a ``JointState``). Joint names, where the message
    has them, must be the actuated joints (``joints`` as in :func:`command_joints`), in
    any order. Raises :class:`MessageError`.

    A command that names a locked joint (:attr:`~i2c_ros.tasks.Task.locked_joints`) is
    refused, not read with that joint skipped: the joint is held at its position as a
    position controller holds it, so an effort for it cannot be applied, and a sender
    that gives one plans a robot whose locked joints move (a planner with the gripper
    planned against a plant that locks it), so its efforts for the other joints are not
    the ones this task needs either. Refusing keeps the rule of every format (exactly the
    actuated joints; an array with an effort per locked joint has the wrong size) and
    says which joints to leave out.
    """
    expected = command_joints(task, joints)
    if hasattr(msg, 'points'):
        if not msg.points:
            raise MessageError('command trajectory has no points')
        names, values = list(msg.joint_names), list(msg.points[0].effort)
    elif hasattr(msg, 'data'):
        names, values = [], list(msg.data)
    else:
        names, values = list(msg.name), list(msg.effort)
    locked = [j for j in names if j in task.locked_joints and j not in expected]
    if locked:
        raise MessageError(f'command names locked joints {locked}, which are held at their '
                           f'positions; send efforts for {expected} only')
    if len(values) != task.nu:
        raise MessageError(f'command has {len(values)} efforts, the task needs {task.nu}')
    if names and sorted(names) != sorted(expected):
        raise MessageError(f'command joints {names}; expected {expected}')
    order = [names.index(j) for j in expected] if names else range(task.nu)
    u = np.array([values[i] for i in order], dtype=float)
    if not np.all(np.isfinite(u)):
        raise MessageError('command holds non-finite values')
    return u


def covariance_from_msg(msg: Any) -> np.ndarray:
    """The matrix of a row-major ``Float64MultiArray`` with ``rows`` and ``cols`` dimensions."""
    rows, cols = (int(d.size) for d in msg.layout.dim[:2])
    return np.asarray(msg.data, dtype=float).reshape(rows, cols)


def plan_states_from_msg(task: Task, msg: Any) -> np.ndarray:
    """The planned states (one row per point, task state order) of a ``JointTrajectory``.

    Raises :class:`MessageError` when a task joint is missing or a point lacks a position
    or velocity per joint.
    """
    names = list(msg.joint_names)
    missing = [j for j in task.joint_names if j not in names]
    if missing:
        raise MessageError(f'plan lacks joints {missing}')
    index = [names.index(j) for j in task.joint_names]
    rows = []
    for p in msg.points:
        pos, vel = list(p.positions), list(p.velocities)
        if len(pos) != len(names) or len(vel) != len(names):
            raise MessageError('plan point without a position and velocity per joint')
        rows.append([pos[i] for i in index] + [vel[i] for i in index])
    return np.asarray(rows, dtype=float).reshape(-1, task.nx)


__all__ = ['COMMAND_FORMATS', 'MessageError', 'command_from_msg', 'command_joints',
           'covariance_from_msg', 'plan_states_from_msg', 'stamp_to_ns', 'state_from_msg']
