"""Forward and inverse kinematics and the gravity torque of a URDF task's robot (Pinocchio).

A URDF task (:func:`~.urdf.urdf_task`) carries an :class:`Arm` (:attr:`Task.arm`): the
robot it plans (its planned joints; locked joints welded, :meth:`.Robot.lock`), the
actuated joints and the end-effector frame. The functions here take the task and joint
positions ``q`` of its :attr:`~i2c_ros.tasks.Task.joint_names` (the first half of the
state), in the URDF's root frame (:attr:`Arm.base_frame`):

- :func:`frame_pose` ``(task, q) -> (p, R)``: the frame's point (with the task's
  ``frame_offset``) and rotation;
- :func:`frame_jacobian` ``(task, q) -> J (6, n)``: ``[dp/dq; omega/dq]``, the point's
  linear and the frame's angular velocity per joint velocity, in the base axes;
- :func:`gravity_torque` ``(task, q) -> (nu,)``: the static torque ``g(q)`` of the
  actuated joints (Pinocchio's ``computeGeneralizedGravity``, the nominal robot);
- :func:`joint_origins` ``(task, q) -> (n, 3)`` with :attr:`Arm.parents`: where each joint
  sits, for drawing the links;
- :func:`inverse_kinematics` ``(task, q0, position, rotation=None) -> q``: damped least
  squares from ``q0`` within the joint limits;
- :func:`rotation_angle`, :func:`quaternion_matrix`, :func:`matrix_quaternion`: rotations.

Every function is safe to call from several threads (each keeps its own Pinocchio data).
A task without an arm (not a URDF task) is one :class:`KinematicsError` line.
"""
from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from i2c_ros.tasks.robots.description import Robot, pinocchio
from i2c_ros.tasks.task import Task

Array = np.ndarray
IK_DAMPING = 1e-6
IK_TOLERANCE = 1e-10
POINT_FRAME = 'i2c_point'
QUATERNION_TOLERANCE = 1e-3
"""How far from 1 a given quaternion's norm may be; within it the quaternion is normalised
(four typed digits, ``0.7071``, pass)."""


class KinematicsError(ValueError):
    """Kinematics asked of a task without a robot model, or of a malformed input."""


@dataclass(frozen=True)
class Arm:
    """A URDF task's robot and end-effector frame (module docstring).

    ``joint``: the joint index the frame moves with (``-1``: no frame); ``offset``: the
    point in that joint's frame; ``rotation``: the frame's rotation in it. ``reach``: a
    bound on the point's distance from ``centre`` (:func:`reach_bound`).
    ``position_index`` and ``orientation_index``: where the point's position and the
    orientation feature sit in the task's ``phi`` (``None``: absent).
    """

    robot: Robot
    actuated: tuple[int, ...]
    frame: str = ''
    joint: int = -1
    offset: Array = field(default_factory=lambda: np.zeros(3))
    rotation: Array = field(default_factory=lambda: np.eye(3))
    position_index: int | None = None
    orientation_index: int | None = None
    model: Any = field(default=None, compare=False, repr=False)
    frame_id: int = field(default=-1, compare=False, repr=False)
    local: threading.local = field(default_factory=threading.local, compare=False, repr=False)

    def __post_init__(self) -> None:
        model = self.robot.model
        if self.joint >= 0:
            pin = pinocchio()
            model = model.copy()
            frame_id = model.addFrame(pin.Frame(
                POINT_FRAME, self.joint + 1, pin.SE3(np.eye(3), np.asarray(self.offset, float)),
                pin.FrameType.OP_FRAME))
            object.__setattr__(self, 'frame_id', int(frame_id))
        object.__setattr__(self, 'model', model)

    @property
    def base_frame(self) -> str:
        """The URDF's root link: the first body frame of Pinocchio's model."""
        return next((str(f.name) for f in self.robot.model.frames
                     if str(f.type) == 'BODY'), '')

    @property
    def parents(self) -> tuple[int, ...]:
        """Each joint's parent joint (``-1``: the base), for :func:`joint_origins`."""
        return self.robot.parents

    @property
    def centre(self) -> Array:
        """The origin of the first joint on the frame's chain (fixed in the base frame)."""
        return np.asarray(self.robot.translations[self.chain[-1]], dtype=float)

    @property
    def chain(self) -> tuple[int, ...]:
        """The joints from the frame's joint back to the base."""
        out, j = [], self.joint
        while j >= 0:
            out.append(j)
            j = self.robot.parents[j]
        return tuple(out)

    @property
    def reach(self) -> float:
        """:func:`reach_bound` of this arm."""
        return reach_bound(self)

    def data(self) -> Any:
        """The Pinocchio data of :attr:`model` for the calling thread."""
        data = getattr(self.local, 'data', None)
        if data is None:
            data = self.model.createData()
            self.local.data = data
        return data

    def pose(self, q: Array) -> tuple[Array, Array]:
        """``(p, R)`` of the frame at positions ``q`` (module docstring)."""
        pin = pinocchio()
        data = self.data()
        pin.framesForwardKinematics(self.model, data, self.robot.pinocchio_q(q))
        placement = data.oMf[self.frame_id]
        return (np.array(placement.translation),
                np.asarray(placement.rotation) @ np.asarray(self.rotation))

    def jacobian(self, q: Array) -> Array:
        """``(6, n)`` Jacobian of the point's position and the frame's rotation."""
        pin = pinocchio()
        return np.array(pin.computeFrameJacobian(
            self.model, self.data(), self.robot.pinocchio_q(q),
            self.frame_id, pin.LOCAL_WORLD_ALIGNED))

    def gravity(self, q: Array) -> Array:
        """The static gravity torque of every joint at ``q`` (the nominal robot)."""
        pin = pinocchio()
        data = self.robot.model.createData()
        return np.asarray(pin.computeGeneralizedGravity(self.robot.model, data,
                                                        self.robot.pinocchio_q(q)))


def reach_bound(arm: Arm) -> float:
    """A bound on the point's distance from :attr:`Arm.centre` over every posture.

    The point is ``t_1 + R_1 (s_1 a_1 + t_2 + R_2 (... + R_k offset))`` along the chain
    (``t_i`` a joint's placement, ``s_i a_i`` a prismatic joint's travel), so its distance
    from the first joint's origin ``t_1`` is at most the sum of the later placements'
    lengths, the offset's and the prismatic joints' largest travels (``inf`` for one
    without limits). Sound (no reachable point lies beyond it) and loose where links fold.
    """
    robot = arm.robot
    chain = arm.chain
    if not chain:
        return 0.0
    total = float(np.linalg.norm(arm.offset))
    total += sum(float(np.linalg.norm(robot.translations[j])) for j in chain[:-1])
    for j in chain:
        if robot.kinds[j] == 'prismatic':
            total += float(max(abs(robot.lower[j]), abs(robot.upper[j])))
    return total


def arm_of(task: Task) -> Arm:
    """The task's :class:`Arm`, or :class:`KinematicsError` for a task without one."""
    arm = task.arm
    if not isinstance(arm, Arm):
        raise KinematicsError(f'task {task.name!r} has no robot model (kinematics need a '
                              'URDF task)')
    return arm


def _positions(task: Task, q: Array) -> Array:
    out = np.asarray(q, dtype=float)
    n = len(task.joint_names)
    if out.shape != (n,) or not np.all(np.isfinite(out)):
        raise KinematicsError(f'q must be {n} finite joint positions of {task.name!r}, '
                              f'got shape {out.shape}')
    return out


def _framed(task: Task) -> Arm:
    arm = arm_of(task)
    if arm.joint < 0:
        raise KinematicsError(f'task {task.name!r} has no end-effector frame (frame=...)')
    return arm


def frame_pose(task: Task, q: Array) -> tuple[Array, Array]:
    """``(p (3,), R (3, 3))`` of the task's end-effector frame at ``q``, base frame."""
    return _framed(task).pose(_positions(task, q))


def frame_jacobian(task: Task, q: Array) -> Array:
    """``(6, n)``: ``[dp/dq; omega/dq]`` of the end-effector frame at ``q``, base axes."""
    return _framed(task).jacobian(_positions(task, q))


def gravity_torque(task: Task, q: Array) -> Array:
    """The static gravity torque ``(nu,)`` of the actuated joints at ``q`` (not clipped)."""
    arm = arm_of(task)
    return arm.gravity(_positions(task, q))[list(arm.actuated)]


def joint_origins(task: Task, q: Array) -> Array:
    """``(n, 3)``: each joint's origin in the base frame at ``q`` (parents: ``Arm.parents``)."""
    arm = arm_of(task)
    pin = pinocchio()
    data = arm.data()
    pin.forwardKinematics(arm.model, data, arm.robot.pinocchio_q(_positions(task, q)))
    return np.array([np.array(data.oMi[j + 1].translation) for j in range(arm.robot.nj)])


def rotation_angle(R: Array, R_target: Array) -> float:
    """The angle (rad, ``0..pi``) of ``R_target' R``, from ``|R - R_target|_F = sqrt(8) sin(a/2)``.

    Accurate near zero, where ``arccos((trace - 1) / 2)`` loses half the digits.
    """
    s = float(np.linalg.norm(np.asarray(R) - np.asarray(R_target))) / np.sqrt(8.0)
    return float(2.0 * np.arcsin(min(1.0, s)))


def quaternion_matrix(quaternion: Array) -> Array:
    """The rotation of a unit quaternion ``(x, y, z, w)`` (normalised here)."""
    x, y, z, w = np.asarray(quaternion, dtype=float) / np.linalg.norm(quaternion)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def matrix_quaternion(R: Array) -> Array:
    """The unit quaternion ``(x, y, z, w)``, ``w >= 0``, of a rotation matrix."""
    pin = pinocchio()
    q = pin.Quaternion(np.asarray(R, dtype=float))
    out = np.array([q.x, q.y, q.z, q.w])
    return out if out[3] >= 0.0 else -out


def _log3(R: Array) -> Array:
    return np.asarray(pinocchio().log3(np.asarray(R, dtype=float)))


def inverse_kinematics(task: Task | Arm, q0: Array, position: Array,
                       rotation: Array | None = None, iterations: int = 200) -> Array:
    """Joint positions reaching ``position`` (and ``rotation``), from ``q0``, within limits.

    Damped least squares on the frame Jacobian, ``dq = J' (J J' + 1e-6 I)^-1 e``, each step
    clipped to the joint limits, until ``|e| < 1e-10`` or ``iterations`` steps; ``e`` is
    the position error, stacked with the rotation error ``log(R* R')`` (base axes, rad)
    when a ``rotation`` is given. Where the target is out of reach the result is the
    least-squares posture nearest it.
    """
    arm = _framed(task) if isinstance(task, Task) else task
    robot, q = arm.robot, np.array(q0, dtype=float)
    rows = 3 if rotation is None else 6
    for _ in range(iterations):
        p, R = arm.pose(q)
        error = np.asarray(position, dtype=float) - p
        if rotation is not None:
            error = np.concatenate([error, _log3(np.asarray(rotation) @ R.T)])
        if np.linalg.norm(error) < IK_TOLERANCE:
            break
        J = arm.jacobian(q)[:rows, :robot.nj]
        q = np.clip(q + J.T @ np.linalg.solve(J @ J.T + IK_DAMPING * np.eye(rows), error),
                    robot.lower, robot.upper)
    return q


__all__ = ['Arm', 'KinematicsError', 'QUATERNION_TOLERANCE', 'arm_of', 'frame_jacobian',
           'frame_pose', 'gravity_torque', 'inverse_kinematics', 'joint_origins',
           'matrix_quaternion', 'quaternion_matrix', 'reach_bound', 'rotation_angle']
