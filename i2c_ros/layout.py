"""The wire layout of the i2c_ros messages, read back into arrays without ROS.

State (``sensor_msgs/JointState``): the pendulum's joint ``pendulum`` carries
``[theta, theta_dot]`` as position and velocity; the cartpole's joints ``cart`` and
``pole`` carry ``[x, theta, x_dot, theta_dot]``. Commands are ``JointState`` with
``effort`` on the task's actuated joints; command covariance is a row-major
``std_msgs/Float64MultiArray`` with labelled dimensions ``rows`` and ``cols``; a plan is a
``trajectory_msgs/JointTrajectory`` whose points hold a state each.

The readers take any object with the message's fields: an rclpy message, an ``mcap_ros2``
or a ``rosbags`` decoded message alike, so the planner node and the bag tools share them.
:mod:`i2c_ros.ros.conversions` writes the same layout into ROS messages.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from i2c_ros.tasks import Task


class MessageError(ValueError):
    """A message that cannot be turned into a valid array (the reason is the text)."""


def stamp_to_ns(stamp: Any) -> int:
    """A ``builtin_interfaces/Time`` (fields ``sec``, ``nanosec``) in integer nanoseconds."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def state_from_msg(task: Task, msg: Any) -> np.ndarray:
    """The state vector of ``task`` from a ``JointState``; raises :class:`MessageError`.

    Joints may come in any order and with extra joints absent; every task joint must have
    a position and a velocity, and every value must be finite.
    """
    names = list(msg.name)
    n = len(task.joint_names)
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


def command_from_msg(task: Task, msg: Any) -> np.ndarray:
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


__all__ = ['MessageError', 'command_from_msg', 'covariance_from_msg', 'plan_states_from_msg',
           'stamp_to_ns', 'state_from_msg']
