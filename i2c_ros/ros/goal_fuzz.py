"""Bad goals for the reliability harness: one message of each kind the planner must refuse.

:func:`bad_goal` makes a ``geometry_msgs/PoseStamped`` (``goal_pose``) or a
``sensor_msgs/JointState`` (``goal_joints``) that is wrong in one way, drawn from
:data:`KINDS` for a URDF task (the planner's refusals, :func:`~i2c_ros.planner.goals.check_goal`
and :mod:`~i2c_ros.planner.goal_messages`):

- ``non_finite_position``, ``non_finite_orientation``: NaN or infinity in the pose;
- ``non_unit_quaternion``: a quaternion of norm well away from 1 (not all zero: that is none);
- ``orientation_without_feature``: an orientation for a task built without the orientation
  feature (a task without that kind of goal);
- ``unknown_frame``: a ``frame_id`` other than the URDF's root link and empty;
- ``beyond_reach``: a point farther from the first joint than the arm's reach bound;
- ``unknown_joint``, ``missing_joint``, ``duplicate_joint``: joint names that are not the
  task's planned joints exactly once each;
- ``length_mismatch``: names and positions (or velocities) of different lengths;
- ``non_finite_joint``, ``outside_limits``, ``velocity_beyond_limit``: a joint's value
  that is not finite or past the URDF's limits.

Every message is stamped ``now``; only the one wrong thing differs from a good goal.
"""
from __future__ import annotations

import math
import random
from typing import Any

import numpy as np
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import JointState

from i2c_ros.ros.conversions import ns_to_stamp
from i2c_ros.tasks import Task
from i2c_ros.tasks.robots.kinematics import arm_of
from i2c_ros.wire import names

POSE_KINDS = ('non_finite_position', 'non_finite_orientation', 'non_unit_quaternion',
              'orientation_without_feature', 'unknown_frame', 'beyond_reach')
JOINT_KINDS = ('unknown_joint', 'missing_joint', 'duplicate_joint', 'length_mismatch',
               'non_finite_joint', 'outside_limits', 'velocity_beyond_limit')
KINDS = POSE_KINDS + JOINT_KINDS
NON_FINITE = (math.nan, math.inf, -math.inf)


def kinds_for(task: Task) -> tuple[str, ...]:
    """The kinds that are bad for ``task`` (an orientation is fine with its feature)."""
    has_orientation = arm_of(task).orientation_index is not None
    return tuple(k for k in KINDS
                 if not (k == 'orientation_without_feature' and has_orientation))


def _unit_quaternion(rng: random.Random) -> list[float]:
    q = np.array([rng.gauss(0.0, 1.0) for _ in range(4)])
    return [float(v) for v in q / np.linalg.norm(q)]


def _pose(task: Task, kind: str, rng: random.Random, stamp_ns: int) -> PoseStamped:
    arm = arm_of(task)
    msg = PoseStamped()
    msg.header.stamp, msg.header.frame_id = ns_to_stamp(stamp_ns), arm.base_frame
    point = list(arm.centre + rng.uniform(0.2, 0.5) * np.array([1.0, 0.0, 0.0]))
    quaternion = [0.0] * 4 if arm.orientation_index is None else _unit_quaternion(rng)
    if kind == 'non_finite_position':
        point[rng.randrange(3)] = rng.choice(NON_FINITE)
    elif kind == 'non_finite_orientation':
        quaternion = _unit_quaternion(rng)
        quaternion[rng.randrange(4)] = rng.choice(NON_FINITE)
    elif kind == 'non_unit_quaternion':
        quaternion = [v * rng.choice((0.2, 0.5, 1.5, 10.0, 1e6)) for v in _unit_quaternion(rng)]
    elif kind == 'orientation_without_feature':
        quaternion = _unit_quaternion(rng)
    elif kind == 'unknown_frame':
        msg.header.frame_id = rng.choice(('map', 'odom', 'tool0', arm.base_frame + '_', ' '))
    elif kind == 'beyond_reach':
        direction = np.array([rng.gauss(0.0, 1.0) for _ in range(3)])
        distance = arm.reach * rng.uniform(1.05, 20.0)
        point = list(arm.centre + distance * direction / np.linalg.norm(direction))
    p, o = msg.pose.position, msg.pose.orientation
    p.x, p.y, p.z = (float(v) for v in point)
    o.x, o.y, o.z, o.w = (float(v) for v in quaternion)
    return msg


def _limited(task: Task, names_: list[str], which: str) -> list[int]:
    """Indices into ``names_`` of the joints with a finite position or velocity limit."""
    out = []
    for k, name in enumerate(names_):
        i = task.joint_names.index(name)
        if which == 'position' and task.position_limits and \
                np.all(np.isfinite(task.position_limits[i])):
            out.append(k)
        if which == 'velocity' and task.velocity_limits and \
                math.isfinite(task.velocity_limits[i]):
            out.append(k)
    return out


def _joints(task: Task, kind: str, rng: random.Random, stamp_ns: int) -> JointState:
    arm_of(task)
    joint_names = [name for name, _, _ in task.goal_joints]
    n = len(joint_names)
    positions = [float(task.x0[task.joint_names.index(name)]) for name in joint_names]
    velocities: list[float] = []
    i = rng.randrange(n)
    limited = _limited(task, joint_names, 'position' if kind == 'outside_limits' else 'velocity')
    if kind in ('outside_limits', 'velocity_beyond_limit') and not limited:
        kind = 'non_finite_joint'  # no finite limit to go past
    if kind == 'unknown_joint':
        joint_names[i] = rng.choice(('joint_x', joint_names[i] + '_', '', 'cart'))
    elif kind == 'missing_joint':
        del joint_names[i], positions[i]
    elif kind == 'duplicate_joint':
        joint_names[i] = joint_names[(i + 1) % n]
    elif kind == 'length_mismatch':
        if rng.random() < 0.5:
            positions.append(0.0)
        else:
            velocities = [0.0] * (n + 1)
    elif kind == 'non_finite_joint':
        positions[i] = rng.choice(NON_FINITE)
    elif kind == 'outside_limits':
        k = rng.choice(limited)
        lower, upper = task.position_limits[task.joint_names.index(joint_names[k])]
        over = rng.uniform(0.01, 3.0)
        positions[k] = float(upper + over if rng.random() < 0.5 else lower - over)
    elif kind == 'velocity_beyond_limit':
        k = rng.choice(limited)
        velocities = [0.0] * n
        velocities[k] = task.velocity_limits[task.joint_names.index(joint_names[k])] * \
            rng.uniform(1.1, 10.0) * rng.choice((-1.0, 1.0))
    msg = JointState()
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.name, msg.position, msg.velocity = joint_names, positions, velocities
    return msg


def bad_goal(task: Task, kind: str, rng: random.Random, stamp_ns: int
             ) -> tuple[str, Any]:
    """``(topic, message)``: a goal for ``task`` wrong in the way ``kind`` names."""
    if kind in POSE_KINDS:
        return names.GOAL_POSE_TOPIC, _pose(task, kind, rng, stamp_ns)
    if kind in JOINT_KINDS:
        return names.GOAL_JOINTS_TOPIC, _joints(task, kind, rng, stamp_ns)
    raise ValueError(f'unknown bad-goal kind {kind!r}; one of {KINDS}')


__all__ = ['JOINT_KINDS', 'KINDS', 'POSE_KINDS', 'bad_goal', 'kinds_for']
