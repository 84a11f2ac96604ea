"""Goals at run time: check a goal, turn it into a task's targets, measure how near it is.

ROS-free; the planner node calls these (and :meth:`RecedingHorizon.set_goal`). The API::

    pose_goal(position, orientation=None, frame_id='')   # the end-effector frame's target
    joints_goal(positions, velocities=None)              # joint targets by name
    check_goal(task, goal) -> None                       # GoalError: one line, the reason
    apply_goal(task, goal, x) -> Task                    # new targets, same compiled model
    goal_error(task, goal, x) -> (float, float | None)   # see goal_error
    goal_reached(error, tol_m, tol_rad) -> bool

A goal changes only the targets of the cost (method section 1: ``z_target`` and
``zT_target``) and, for the orientation, which weight counts; the features, the weights'
values and the compiled model are the task's, so the solver needs no new code. A pose goal
on a URDF task sets the frame's point ``p*`` (and its rotation ``R*``), a posture ``q*`` by
inverse kinematics from the current state (damped least squares in the planned joints'
space, within their limits; :func:`~i2c_ros.tasks.robots.kinematics.inverse_kinematics`),
zero velocities and the gravity torque at ``q*`` as the torque target, as
:func:`~i2c_ros.tasks.robots.urdf.urdf_task` builds them. A joints goal sets ``q*`` (and
velocities) directly, and on a URDF task the point and rotation targets at ``q*`` by forward
kinematics, so that no term of the cost pulls elsewhere. A pose goal without an orientation
leaves the orientation cost at zero; with one, ``orientation_weight`` counts.

Which tasks take which goal: URDF tasks with an end-effector frame take both (a pose goal's
orientation only where the task has the orientation feature,
:attr:`Task.target_orientation_index`); a task's :attr:`Task.goal_joints` name the joints a
joints goal sets (every planned joint of a URDF task, the cartpole's cart); a task with
neither (the pendulum) takes none.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace

import numpy as np

from i2c_ros.tasks.robots.kinematics import (
    QUATERNION_TOLERANCE,
    Arm,
    inverse_kinematics,
    quaternion_matrix,
    rotation_angle,
)
from i2c_ros.tasks.task import Task
from i2c_ros.tasks.weights import weight_matrices

Array = np.ndarray
IK_ITERATIONS = 100
KINDS = ('pose', 'joints')


class GoalError(ValueError):
    """A goal the planner refuses; the message is one line naming the reason."""


def _numbers(name: str, value: object) -> Array:
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise GoalError(f'goal {name} must be numbers, got {value!r}') from None


def _by_name(name: str, value: Mapping[str, object] | None) -> dict[str, float] | None:
    if value is None:
        return None
    try:
        return {str(k): float(v) for k, v in dict(value).items()}  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise GoalError(f'goal {name} must map joint names to numbers, got {value!r}') from None


@dataclass(frozen=True)
class Goal:
    """A target for the planner (module docstring); :func:`check_goal` validates it.

    ``kind`` ``'pose'``: ``position`` (3,) of the task's end-effector point and, unless
    ``None``, ``orientation`` (4,) ``(x, y, z, w)`` of its frame, in ``frame_id`` (the
    URDF's root link, or ``''`` for it). ``kind`` ``'joints'``: ``joints`` positions by
    name and optional ``velocities`` by name (those not given: zero).
    """

    kind: str
    position: Array | None = None
    orientation: Array | None = None
    joints: Mapping[str, float] = field(default_factory=dict)
    velocities: Mapping[str, float] | None = None
    frame_id: str = ''



def pose_goal(position: object, orientation: object = None, frame_id: str = '') -> Goal:
    """A pose :class:`Goal`; an all-zero ``orientation`` (ROS's unset quaternion) means none."""
    quaternion = None if orientation is None else _numbers('orientation', orientation)
    if quaternion is not None and quaternion.shape == (4,) and not np.any(quaternion):
        quaternion = None
    return Goal('pose', _numbers('position', position), quaternion, frame_id=str(frame_id))


def joints_goal(positions: Mapping[str, object],
                velocities: Mapping[str, object] | None = None) -> Goal:
    """A joints :class:`Goal`: positions (and velocities) by joint name."""
    return Goal('joints', joints=_by_name('joints', positions) or {},
                velocities=_by_name('velocities', velocities))


def _arm(task: Task) -> Arm | None:
    return task.arm if isinstance(task.arm, Arm) else None


def _finite(name: str, value: object, n: int) -> Array:
    """``value`` as ``n`` finite numbers, else :class:`GoalError`."""
    out = None if value is None else _numbers(name, value)
    if out is None or out.shape != (n,) or not np.all(np.isfinite(out)):
        shown = None if out is None else out.tolist()
        raise GoalError(f'goal {name} must be {n} finite numbers, got {shown}')
    return out


def _check_pose(task: Task, goal: Goal) -> None:
    arm = _arm(task)
    if arm is None or arm.joint < 0:
        raise GoalError(f'task {task.name!r} takes no pose goal (no end-effector frame)')
    position = _finite('position', goal.position, 3)
    if goal.frame_id not in ('', arm.base_frame):
        raise GoalError(f'goal frame {goal.frame_id!r} cannot be transformed: give the '
                        f"robot's base frame {arm.base_frame!r} or ''")
    if goal.orientation is not None:
        norm = float(np.linalg.norm(_finite('orientation', goal.orientation, 4)))
        if abs(norm - 1.0) > QUATERNION_TOLERANCE:
            raise GoalError(f'goal orientation is not a unit quaternion (norm {norm:.4g}, '
                            f'tolerance {QUATERNION_TOLERANCE:g})')
        if task.target_orientation_index is None:
            raise GoalError(f'task {task.name!r} takes no orientation goal (build it with '
                            'orientation_weight or target_orientation)')
    distance = float(np.linalg.norm(position - arm.centre))
    if distance > arm.reach:
        raise GoalError(f'goal point {position.tolist()} is {distance:.3g} m from the '
                        f"arm's first joint, beyond its reach of {arm.reach:.3g} m")


def _check_names(task: Task, goal: Goal) -> None:
    known = [name for name, _, _ in task.goal_joints]
    given = [str(j) for j in goal.joints]
    locked = [j for j in given if j in task.locked_joints]
    if locked:
        raise GoalError(f'goal joints {locked} are locked, not planned, in {task.name!r}')
    unknown = [j for j in given if j not in known]
    if unknown:
        raise GoalError(f'unknown goal joints {unknown}; {task.name!r} takes {known}')
    missing = [j for j in known if j not in given]
    if missing:
        raise GoalError(f'goal joints {missing} missing; {task.name!r} needs all of {known}')
    extra = [j for j in (goal.velocities or {}) if j not in known]
    if extra:
        raise GoalError(f'goal velocities of unknown joints {extra}; {task.name!r} takes '
                        f'{known}')


def _check_limits(task: Task, goal: Goal) -> None:
    velocities = _by_name('velocities', goal.velocities) or {}
    for name, value in (_by_name('joints', goal.joints) or {}).items():
        velocity = velocities.get(name, 0.0)
        if not (np.isfinite(value) and np.isfinite(velocity)):
            raise GoalError(f'goal joint {name!r} must be finite, got position {value!r}, '
                            f'velocity {velocity!r}')
        i = task.joint_names.index(name) if name in task.joint_names else -1
        if i >= 0 and task.position_limits:
            lower, upper = task.position_limits[i]
            if not lower <= value <= upper:
                raise GoalError(f'goal joint {name!r} position {value:g} is outside its '
                                f'limits [{lower:g}, {upper:g}]')
        if i >= 0 and task.velocity_limits and abs(velocity) > task.velocity_limits[i]:
            raise GoalError(f'goal joint {name!r} velocity {velocity:g} is beyond its limit '
                            f'{task.velocity_limits[i]:g}')


def check_goal(task: Task, goal: Goal) -> None:
    """Raise :class:`GoalError` (one line) unless ``task`` can take ``goal``.

    The reasons, in this order: an unknown kind; a task without that kind of goal; a
    position or orientation that is not finite; a frame other than the URDF's root link
    or ``''``; a quaternion whose norm is more than :data:`QUATERNION_TOLERANCE` from 1;
    an orientation for a task without the orientation feature; a point beyond the arm's
    reach (:func:`~i2c_ros.tasks.robots.kinematics.reach_bound`); locked, unknown or
    missing joint names; a joint value that is not finite; a position outside the
    joint's URDF limits; a velocity beyond the joint's limit.
    """
    if not isinstance(goal, Goal) or goal.kind not in KINDS:
        kind = goal.kind if isinstance(goal, Goal) else type(goal).__name__
        raise GoalError(f'goal kind must be one of {KINDS}, got {kind!r}')
    if goal.kind == 'pose':
        _check_pose(task, goal)
        return
    if not task.goal_joints:
        raise GoalError(f'task {task.name!r} takes no joints goal')
    _check_names(task, goal)
    _check_limits(task, goal)


def _state(task: Task, x: Array) -> Array:
    out = np.asarray(x, dtype=float)
    if out.shape != (task.nx,) or not np.all(np.isfinite(out)):
        raise GoalError(f'the current state must be {task.nx} finite numbers, got shape '
                        f'{out.shape}')
    return out


def _frame_targets(task: Task, arm: Arm, q: Array, R: Array | None,
                   target: Array, orientation: Array | None) -> Task:
    """``task`` with the URDF targets of posture ``q``, point ``target`` and rotation ``R``."""
    n, nphi = arm.robot.nj, task.nphi
    z, zT = task.z_target.copy(), task.zT_target.copy()
    z[:n], zT[:n] = q, q
    k = arm.position_index
    if k is not None:
        z[k:k + 3], zT[k:k + 3] = target, target
    i = task.target_orientation_index
    if i is not None:
        r = (arm.pose(q)[1] if R is None else R).ravel(order='F') / np.sqrt(2.0)
        z[i:i + 9], zT[i:i + 9] = r, r
    z[nphi:] = np.clip(arm.gravity(q)[list(arm.actuated)], task.u_min, task.u_max)
    quaternion = None if orientation is None else \
        tuple(float(c) for c in orientation / np.linalg.norm(orientation))
    changes: dict[str, object] = dict(z_target=z, zT_target=zT,
                                      target_position_index=arm.position_index,
                                      target_orientation=quaternion)
    weights = task.cost_weights
    if weights is not None and i is not None:
        n_position = 3 if arm.position_index is not None else 0
        changes.update(zip(('Q', 'R', 'Qf'), weight_matrices(
            weights, n, task.u_max, n_position, 9, quaternion is not None)))
    return replace(task, **changes)  # type: ignore[arg-type]


def _pose_of(goal: Goal) -> tuple[Array, Array | None]:
    """The (checked) goal's position and quaternion as arrays."""
    position = np.asarray(goal.position, dtype=float)
    return position, None if goal.orientation is None else np.asarray(goal.orientation, float)


def _apply_pose(task: Task, arm: Arm, goal: Goal, x: Array) -> Task:
    position, orientation = _pose_of(goal)
    n = arm.robot.nj
    q0 = np.clip(x[:n], arm.robot.lower, arm.robot.upper)
    R = None if orientation is None else quaternion_matrix(orientation)
    q = inverse_kinematics(arm, q0, position, R, iterations=IK_ITERATIONS)
    task = _frame_targets(task, arm, q, R, position, orientation)
    z, zT = task.z_target.copy(), task.zT_target.copy()
    z[n:2 * n], zT[n:2 * n] = 0.0, 0.0
    return replace(task, z_target=z, zT_target=zT)


def _apply_joints(task: Task, goal: Goal) -> Task:
    z, zT = task.z_target.copy(), task.zT_target.copy()
    positions = _by_name('joints', goal.joints) or {}
    velocities = _by_name('velocities', goal.velocities) or {}
    for name, position, velocity in task.goal_joints:
        z[position] = zT[position] = positions[name]
        z[velocity] = zT[velocity] = velocities.get(name, 0.0)
    task = replace(task, z_target=z, zT_target=zT)
    arm = _arm(task)
    if arm is None:
        return task
    q = z[:arm.robot.nj].copy()
    if arm.joint < 0:
        z[task.nphi:] = np.clip(arm.gravity(q)[list(arm.actuated)], task.u_min, task.u_max)
        return replace(task, z_target=z)
    return _frame_targets(task, arm, q, None, arm.pose(q)[0], None)


def apply_goal(task: Task, goal: Goal, x: Array) -> Task:
    """``task`` with the targets of ``goal`` (module docstring) from the current state ``x``.

    :func:`check_goal` first (:class:`GoalError`); a new :class:`Task` (the compiled
    model, features and weight values shared), ``task`` unchanged.
    """
    check_goal(task, goal)
    x = _state(task, x)
    arm = _arm(task)
    if goal.kind == 'pose':
        assert arm is not None
        return _apply_pose(task, arm, goal, x)
    return _apply_joints(task, goal)


def _joint_errors(task: Task, goal: Goal, x: Array) -> tuple[float, float | None]:
    phi = np.asarray(task.phi(x[None]), dtype=float)[0]
    positions = _by_name('joints', goal.joints) or {}
    linear, angular = [0.0], list[float]()
    for name, position, _ in task.goal_joints:
        error = abs(float(phi[position]) - positions[name])
        i = task.joint_names.index(name) if name in task.joint_names else -1
        kind = task.joint_kinds[i] if task.joint_kinds and i >= 0 else 'prismatic'
        (linear if kind == 'prismatic' else angular).append(error)
    return max(linear), (max(angular) if angular else None)


def goal_error(task: Task, goal: Goal, x: Array) -> tuple[float, float | None]:
    """How far the state ``x`` is from ``goal``: ``(metres, radians or None)``.

    Pose goal: the end-effector point's distance from the goal point (m) and the angle
    between the frame's rotation and the goal's (rad; ``None`` without an orientation).
    Joints goal: the largest position error of the prismatic joints (m; 0 without any) and
    of the revolute and continuous ones (rad; ``None`` without any); the joints of a task
    without joint kinds (the cartpole's cart) count as prismatic. Velocities are not
    counted.
    """
    check_goal(task, goal)
    x = _state(task, x)
    if goal.kind == 'joints':
        return _joint_errors(task, goal, x)
    arm = _arm(task)
    assert arm is not None
    position, orientation = _pose_of(goal)
    p, R = arm.pose(x[:arm.robot.nj])
    distance = float(np.linalg.norm(p - position))
    if orientation is None:
        return distance, None
    return distance, rotation_angle(R, quaternion_matrix(orientation))


def goal_reached(error: tuple[float, float | None], tol_m: float, tol_rad: float) -> bool:
    """Whether ``error`` (:func:`goal_error`) is within ``tol_m`` and ``tol_rad``."""
    metres, radians = error
    return bool(metres <= tol_m and (radians is None or radians <= tol_rad))


__all__ = ['Goal', 'GoalError', 'IK_ITERATIONS', 'QUATERNION_TOLERANCE', 'apply_goal',
           'check_goal', 'goal_error', 'goal_reached', 'joints_goal', 'pose_goal']
