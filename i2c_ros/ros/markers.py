"""``plan_markers``: the plan's visual points and their covariance ellipses, for RViz/Foxglove.

A task's *visual points* are the places in space, in metres, that a viewer wants to see:
the pendulum's tip (``theta = 0`` upright, in the x-z plane, z up) and the cartpole's cart
and pole tip; a task object with a ``visual_points(states) -> (N, P, 3)`` method (a
:class:`~i2c_ros.tasks.Task` subclass) gives its own. Any other task (the URDF robots, a
user's task) has none, and the planner publishes no markers for it: its state holds joint
angles, which are no places in space (the ``plan`` topic carries its joint trajectory).
:func:`plan_markers` turns a plan (the posterior state means and covariances over the
horizon) into a ``MarkerArray``: first a ``DELETEALL`` (so that a shorter plan leaves no
stale markers), then per visual point a ``LINE_STRIP`` of the planned path (namespace
``path``) and ``SPHERE`` ellipsoids of its two-sigma region at every ``stride``-th step
(namespace ``covariance``), each the point covariance ``J Sigma_x J'`` of the state
covariance through the Jacobian ``J`` of the visual points (central differences).
"""
from __future__ import annotations

from collections.abc import Callable

import numpy as np
from geometry_msgs.msg import Point, Quaternion
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from i2c_ros.ros.conversions import ns_to_stamp
from i2c_ros.tasks import Task

SIGMAS = 2.0
"""Ellipsoid half-axes in standard deviations."""
MIN_SCALE = 1e-3
"""Smallest ellipsoid diameter (metres), so that a flat or certain direction still shows."""
ELLIPSES = 20
"""About this many ellipsoids per visual point along a plan."""
COLORS = ((0.1, 0.6, 1.0), (1.0, 0.5, 0.1), (0.2, 0.8, 0.3), (0.8, 0.2, 0.8))

PointFunction = Callable[[np.ndarray], np.ndarray]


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
    """Visual points ``(N, P, 3)`` at ``means`` and their covariances ``(N, P, 3, 3)``."""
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


def plan_markers(points: PointFunction, means: np.ndarray, covs: np.ndarray, stamp_ns: int,
                 frame_id: str, width: float = 0.02) -> MarkerArray:
    """The ``MarkerArray`` of a plan (module docstring); empty for non-finite arrays."""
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
    steps, count = centre.shape[0], centre.shape[1]
    stride = max(1, -(-steps // ELLIPSES))
    markers = [clear]
    for p in range(count):
        r, g, b = COLORS[p % len(COLORS)]
        path = Marker(ns='path', id=p, type=Marker.LINE_STRIP, action=Marker.ADD)
        path.header.stamp, path.header.frame_id = stamp, frame_id
        path.pose.orientation.w = 1.0
        path.scale.x = width
        path.color = ColorRGBA(r=r, g=g, b=b, a=1.0)
        path.points = [Point(x=float(c[0]), y=float(c[1]), z=float(c[2]))
                       for c in centre[:, p]]
        markers.append(path)
        for t in sorted({*range(0, steps, stride), steps - 1}):
            position, orientation, scale = ellipsoid(centre[t, p], cov[t, p])
            m = Marker(ns='covariance', id=p * 100000 + t, type=Marker.SPHERE,
                       action=Marker.ADD)
            m.header.stamp, m.header.frame_id = stamp, frame_id
            m.pose.position, m.pose.orientation = position, orientation
            m.scale.x, m.scale.y, m.scale.z = (float(v) for v in scale)
            m.color = ColorRGBA(r=r, g=g, b=b, a=0.3)
            markers.append(m)
    out.markers = markers
    return out


__all__ = ['ELLIPSES', 'SIGMAS', 'ellipsoid', 'plan_markers', 'point_covariances',
           'visual_points']
