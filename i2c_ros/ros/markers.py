"""Markers for RViz/Foxglove: the plan's points with their covariance ellipses, and the robot.

A task's *visual points* are the places in space, in metres, that a viewer wants to see:
the pendulum's tip (``theta = 0`` upright, in the x-z plane, z up), the cartpole's cart
and pole tip, and a URDF task's end-effector point (:class:`FramePoints`: the frame's
point by forward kinematics, in the URDF's root frame); a task object with a
``visual_points(states) -> (N, P, 3)`` method (a :class:`~i2c_ros.tasks.Task` subclass)
gives its own. Any other task (a user's task without that method, a URDF task without an
end-effector frame) has none, and the planner publishes no plan markers for it: its state
holds joint angles, which are no places in space (the ``plan`` topic carries its joint
trajectory).

:func:`plan_markers` turns a plan (the posterior state means and covariances over the
horizon) into a ``MarkerArray``: first a ``DELETEALL`` (so that a shorter plan leaves no
stale markers), then per visual point a ``LINE_STRIP`` of the planned path (namespace
``path``) and ``SPHERE`` ellipsoids of its two-sigma region at every ``stride``-th step
(namespace ``covariance``), each the point covariance ``J Sigma_x J'`` of the state
covariance through the Jacobian ``J`` of the visual points: central differences, or for a
URDF task the frame's exact position Jacobian
(:func:`~i2c_ros.tasks.robots.kinematics.frame_jacobian`). For a URDF task the markers are
in the URDF's root frame and add the active goal (:func:`goal_markers`: a sphere at the
target point, namespace ``goal``, and with an orientation goal the target frame's axes as
arrows, x red, y green, z blue, namespace ``goal_axes``).

:func:`robot_markers` draws a robot from its joint origins
(:func:`~i2c_ros.tasks.robots.kinematics.joint_origins`): a ``LINE_LIST`` of its links
(namespace ``links``: each joint's origin to its parent's, the first joints' to the root
frame's origin, and the frame's joint to the end-effector point) and a ``SPHERE_LIST`` of
its joints (namespace ``joints``); :func:`arm_markers` does so for a URDF task's state.
The simulator publishes them on ``robot_markers``. Every builder is a pure function of
arrays (and the task's kinematics), with no ROS node.
"""
from __future__ import annotations

from collections.abc import Callable

import numpy as np
from geometry_msgs.msg import Point, Quaternion
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from i2c_ros.ros.conversions import ns_to_stamp
from i2c_ros.tasks import Task
from i2c_ros.tasks.robots.kinematics import (
    Arm,
    frame_jacobian,
    frame_pose,
    joint_origins,
    quaternion_matrix,
)

SIGMAS = 2.0
"""Ellipsoid half-axes in standard deviations."""
MIN_SCALE = 1e-3
"""Smallest ellipsoid diameter (metres), so that a flat or certain direction still shows."""
ELLIPSES = 20
"""About this many ellipsoids per visual point along a plan."""
COLORS = ((0.1, 0.6, 1.0), (1.0, 0.5, 0.1), (0.2, 0.8, 0.3), (0.8, 0.2, 0.8))
GOAL_DIAMETER = 0.03
"""Diameter (m) of the goal's sphere."""
AXIS_LENGTH = 0.1
"""Length (m) of the goal frame's axis arrows."""
LINK_WIDTH = 0.02
"""Line width (m) of the robot's links; its joints' spheres are twice as wide."""

PointFunction = Callable[[np.ndarray], np.ndarray]


class FramePoints:
    """A URDF task's end-effector point as its one visual point (module docstring).

    Called with states ``(N, nx)``: the points ``(N, 1, 3)`` in the root frame
    (:attr:`frame_id`); :meth:`covariances` gives their covariances through the frame's
    exact position Jacobian. :attr:`task` is the task it was made for (its arm and, for
    :func:`plan_markers` without a newer task, its goal).
    """

    def __init__(self, task: Task) -> None:
        arm = task.arm
        if not isinstance(arm, Arm) or arm.joint < 0:
            raise ValueError(f'task {task.name!r} has no end-effector frame')
        self.task = task
        self.frame_id = arm.base_frame
        self._n = len(task.joint_names)

    def __call__(self, xs: np.ndarray) -> np.ndarray:
        """The end-effector point of each state: ``(N, 1, 3)``."""
        states = np.asarray(xs, dtype=float)
        return np.array([frame_pose(self.task, x[:self._n])[0] for x in states])[:, None]

    def covariances(self, means: np.ndarray, covs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Points ``(N, 1, 3)`` at ``means`` and their covariances ``J_p Sigma_q J_p'``."""
        n = self._n
        centre = self(means)
        cov = np.empty((len(means), 1, 3, 3))
        for t, (x, sigma) in enumerate(zip(means, covs, strict=True)):
            J = frame_jacobian(self.task, x[:n])[:3]
            cov[t, 0] = J @ sigma[:n, :n] @ J.T
        return centre, 0.5 * (cov + np.swapaxes(cov, -1, -2))


def _param(task: Task, index: int, default: float) -> float:
    compiled = task.compiled
    if compiled is None or compiled.params.size <= index:
        return default
    return float(compiled.params[index])


def visual_points(task: Task) -> PointFunction | None:
    """``states (N, nx) -> points (N, P, 3)`` of ``task``; ``None``: it has none (above)."""
    own = getattr(task, 'visual_points', None)
    if callable(own):
        return lambda xs: np.asarray(own(xs), dtype=float)
    if isinstance(task.arm, Arm) and task.arm.joint >= 0:
        return FramePoints(task)
    if task.name == 'pendulum' and task.nx == 2:
        length = _param(task, 2, 1.0)

        def pendulum(xs: np.ndarray) -> np.ndarray:
            th = xs[:, 0]
            zero = np.zeros_like(th)
            return np.stack([length * np.sin(th), zero, length * np.cos(th)], axis=-1)[:, None]
        return pendulum
    if task.name == 'cartpole' and task.nx == 4:
        pole = 2.0 * _param(task, 4, 0.5)  # the model's length is the half-length

        def cartpole(xs: np.ndarray) -> np.ndarray:
            x, th = xs[:, 0], xs[:, 1]
            zero = np.zeros_like(x)
            cart = np.stack([x, zero, zero], axis=-1)
            tip = np.stack([x + pole * np.sin(th), zero, pole * np.cos(th)], axis=-1)
            return np.stack([cart, tip], axis=1)
        return cartpole
    return None


def point_covariances(points: PointFunction, means: np.ndarray, covs: np.ndarray,
                      eps: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """Visual points ``(N, P, 3)`` at ``means`` and their covariances ``(N, P, 3, 3)``.

    Through the exact Jacobian for :class:`FramePoints`, else by central differences.
    """
    if isinstance(points, FramePoints):
        return points.covariances(means, covs)
    n, nx = means.shape
    centre = points(means)
    jac = np.zeros(centre.shape + (nx,))
    for i in range(nx):
        step = np.zeros(nx)
        step[i] = eps
        jac[..., i] = (points(means + step) - points(means - step)) / (2.0 * eps)
    cov = np.einsum('npai,nij,npbj->npab', jac, covs, jac)
    return centre, 0.5 * (cov + np.swapaxes(cov, -1, -2))


def _quaternion(rotation: np.ndarray) -> Quaternion:
    """The unit quaternion of a proper rotation matrix (Shepperd's method)."""
    m = rotation
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0:
        s = 2.0 * np.sqrt(trace + 1.0)
        w, x, y, z = 0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, \
            (m[1, 0] - m[0, 1]) / s
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        w, x, y, z = (m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, \
            (m[0, 2] + m[2, 0]) / s
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        w, x, y, z = (m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, \
            (m[1, 2] + m[2, 1]) / s
    else:
        s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        w, x, y, z = (m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, \
            (m[1, 2] + m[2, 1]) / s, 0.25 * s
    q = np.array([x, y, z, w], dtype=float)
    q /= np.linalg.norm(q)
    return Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3]))


def ellipsoid(centre: np.ndarray, cov: np.ndarray) -> tuple[Point, Quaternion, np.ndarray]:
    """Position, orientation and diameters of the ``SIGMAS`` ellipsoid of ``N(centre, cov)``."""
    lam, vectors = np.linalg.eigh(cov)
    if np.linalg.det(vectors) < 0:
        vectors[:, 0] = -vectors[:, 0]
    scale = np.maximum(2.0 * SIGMAS * np.sqrt(np.clip(lam, 0.0, None)), MIN_SCALE)
    position = Point(x=float(centre[0]), y=float(centre[1]), z=float(centre[2]))
    return position, _quaternion(vectors), scale


def _header(marker: Marker, stamp: object, frame_id: str) -> Marker:
    marker.header.stamp, marker.header.frame_id = stamp, frame_id
    marker.pose.orientation.w = 1.0
    return marker


def _point(p: np.ndarray) -> Point:
    return Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))


def _path_markers(centre: np.ndarray, cov: np.ndarray, stamp: object, frame_id: str,
                  width: float) -> list[Marker]:
    """Per visual point its path and its ellipsoids (module docstring)."""
    steps, count = centre.shape[0], centre.shape[1]
    stride = max(1, -(-steps // ELLIPSES))
    markers = []
    for p in range(count):
        r, g, b = COLORS[p % len(COLORS)]
        path = _header(Marker(ns='path', id=p, type=Marker.LINE_STRIP, action=Marker.ADD),
                       stamp, frame_id)
        path.scale.x = width
        path.color = ColorRGBA(r=r, g=g, b=b, a=1.0)
        path.points = [_point(c) for c in centre[:, p]]
        markers.append(path)
        for t in sorted({*range(0, steps, stride), steps - 1}):
            position, orientation, scale = ellipsoid(centre[t, p], cov[t, p])
            m = _header(Marker(ns='covariance', id=p * 100000 + t, type=Marker.SPHERE,
                               action=Marker.ADD), stamp, frame_id)
            m.pose.position, m.pose.orientation = position, orientation
            m.scale.x, m.scale.y, m.scale.z = (float(v) for v in scale)
            m.color = ColorRGBA(r=r, g=g, b=b, a=0.3)
            markers.append(m)
    return markers


def goal_markers(position: np.ndarray, orientation: np.ndarray | None, stamp_ns: int,
                 frame_id: str) -> list[Marker]:
    """A goal's markers: a sphere at ``position``, and its frame's axes (module docstring).

    The axes as three arrows with an ``orientation`` quaternion ``(x, y, z, w)``.

    Nothing for a non-finite position; no arrows for a non-finite orientation.
    """
    p = np.asarray(position, dtype=float)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        return []
    stamp = ns_to_stamp(stamp_ns)
    sphere = _header(Marker(ns='goal', id=0, type=Marker.SPHERE, action=Marker.ADD),
                     stamp, frame_id)
    sphere.pose.position = _point(p)
    sphere.scale.x = sphere.scale.y = sphere.scale.z = GOAL_DIAMETER
    sphere.color = ColorRGBA(r=1.0, g=0.85, b=0.0, a=0.9)
    out = [sphere]
    q = None if orientation is None else np.asarray(orientation, dtype=float)
    if q is None or q.shape != (4,) or not np.all(np.isfinite(q)) or not np.any(q):
        return out
    R = quaternion_matrix(q)
    for k in range(3):
        arrow = _header(Marker(ns='goal_axes', id=k, type=Marker.ARROW, action=Marker.ADD),
                        stamp, frame_id)
        arrow.points = [_point(p), _point(p + AXIS_LENGTH * R[:, k])]
        arrow.scale.x, arrow.scale.y, arrow.scale.z = 0.01, 0.02, 0.02
        arrow.color = ColorRGBA(r=float(k == 0), g=float(k == 1), b=float(k == 2), a=1.0)
        out.append(arrow)
    return out


def task_goal(task: Task) -> tuple[np.ndarray, np.ndarray | None] | None:
    """A URDF task's active goal: its target point and quaternion (``None``: none)."""
    i = task.target_position_index
    if i is None:
        return None
    quaternion = task.target_orientation
    return (np.asarray(task.z_target[i:i + 3], dtype=float),
            None if quaternion is None else np.asarray(quaternion, dtype=float))


def plan_markers(points: PointFunction, means: np.ndarray, covs: np.ndarray, stamp_ns: int,
                 frame_id: str, width: float = 0.02, task: Task | None = None) -> MarkerArray:
    """The ``MarkerArray`` of a plan (module docstring); empty for non-finite arrays.

    With :class:`FramePoints` (a URDF task) the markers are in the URDF's root frame, not
    ``frame_id``, and add the goal of ``task`` (the planner's current task, whose targets
    follow the goals), else of the task the points were made for.
    """
    if isinstance(points, FramePoints):
        frame_id = points.frame_id
    out = MarkerArray()
    clear = Marker(action=Marker.DELETEALL)
    clear.header.frame_id = frame_id
    out.markers = [clear]
    if not (np.all(np.isfinite(means)) and np.all(np.isfinite(covs))):
        return out
    centre, cov = point_covariances(points, means, covs)
    if not (np.all(np.isfinite(centre)) and np.all(np.isfinite(cov))):
        return out
    stamp = ns_to_stamp(stamp_ns)
    markers = [clear, *_path_markers(centre, cov, stamp, frame_id, width)]
    if isinstance(points, FramePoints):
        goal = task_goal(task or points.task)
        if goal is not None:
            markers += goal_markers(goal[0], goal[1], stamp_ns, frame_id)
    out.markers = markers
    return out


def robot_markers(origins: np.ndarray, parents: tuple[int, ...] | list[int], stamp_ns: int,
                  frame_id: str, tip: tuple[int, np.ndarray] | None = None,
                  width: float = LINK_WIDTH) -> MarkerArray:
    """A robot's links and joints (module docstring) from its joint ``origins`` ``(n, 3)``.

    ``parents[j]`` is joint ``j``'s parent (``-1``: the root frame, drawn from its origin);
    ``tip`` ``(joint, point)`` adds the link from that joint to the end-effector point.
    Empty (no markers) for non-finite origins.
    """
    origins = np.asarray(origins, dtype=float)
    out = MarkerArray()
    if origins.ndim != 2 or origins.shape[1] != 3 or len(parents) != len(origins) or \
            not np.all(np.isfinite(origins)):
        return out
    segments = [(np.zeros(3) if parent < 0 else origins[parent], origins[j])
                for j, parent in enumerate(parents)]
    if tip is not None and np.all(np.isfinite(tip[1])):
        segments.append((origins[tip[0]], np.asarray(tip[1], dtype=float)))
    stamp = ns_to_stamp(stamp_ns)
    links = _header(Marker(ns='links', id=0, type=Marker.LINE_LIST, action=Marker.ADD),
                    stamp, frame_id)
    links.scale.x = width
    links.color = ColorRGBA(r=0.6, g=0.6, b=0.65, a=1.0)
    links.points = [_point(p) for segment in segments for p in segment]
    joints = _header(Marker(ns='joints', id=0, type=Marker.SPHERE_LIST, action=Marker.ADD),
                     stamp, frame_id)
    joints.scale.x = joints.scale.y = joints.scale.z = 2.0 * width
    joints.color = ColorRGBA(r=0.1, g=0.6, b=1.0, a=1.0)
    joints.points = [_point(p) for p in origins]
    out.markers = [links, joints]
    return out


def arm_markers(task: Task, x: np.ndarray, stamp_ns: int) -> MarkerArray:
    """:func:`robot_markers` of a URDF task at state ``x``, in the URDF's root frame.

    Empty for a task without a robot model or a non-finite state.
    """
    arm = task.arm
    n = len(task.joint_names)
    q = np.asarray(x, dtype=float)[:n]
    if not isinstance(arm, Arm) or not np.all(np.isfinite(q)):
        return MarkerArray()
    tip = (arm.joint, frame_pose(task, q)[0]) if arm.joint >= 0 else None
    return robot_markers(joint_origins(task, q), arm.parents, stamp_ns, arm.base_frame, tip)


__all__ = ['ELLIPSES', 'SIGMAS', 'FramePoints', 'arm_markers', 'ellipsoid', 'goal_markers',
           'plan_markers', 'point_covariances', 'robot_markers', 'task_goal', 'visual_points']
