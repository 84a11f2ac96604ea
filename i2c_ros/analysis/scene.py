"""What the animation of a run draws (:mod:`~i2c_ros.analysis.animation`), in metres.

A :class:`Scene` holds one :class:`Frame` per shown state, the lines that never move and
the goals; a :class:`View` projects base-frame points onto pixels (orthographic: two of the
base frame's axes, one scale for every view so lengths compare). Geometry by task:

- a URDF task: the joints' origins (:func:`~i2c_ros.tasks.robots.kinematics.joint_origins`),
  a link from each joint's parent's origin (the base's origin for the first) to its own,
  and one from the end-effector's joint to its point
  (:func:`~i2c_ros.tasks.robots.kinematics.frame_pose`); the tool is that point;
- the pendulum: a pole of :data:`PENDULUM_LENGTH` from the pivot, ``theta = 0`` up; the
  tool is its tip, the upright a fixed line;
- the cart-pole: a cart of :data:`CART_SIZE` at ``x`` on a rail, a pole of
  :data:`POLE_LENGTH` from it (``theta = 0`` up); the tool is the pole's tip.

Views: front (x right, z up) and top (x right, y up); a flat scene (:meth:`Scene.plane`)
in one view of its plane. A goal's point: a pose goal's position; a joints goal's tool
point (for the cart-pole the cart) at the task's initial posture with the goal's joints
set. A run without goals shows
the task's Cartesian target (its ``target_position_index`` in ``z_target``) from the start.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from i2c_ros.tasks.task import Task

Array = np.ndarray
PENDULUM_LENGTH = 1.0
"""The drawn pendulum's length (m; the shipped model's)."""
POLE_LENGTH = 2 * 0.3365
"""The drawn cart-pole's pole (m: twice the shipped model's half-length)."""
CART_SIZE = (0.3, 0.15)
"""The drawn cart's width and height (m)."""
FLAT = 0.1
"""A scene whose extent along one axis is below this share of its largest is drawn in one
view of its plane."""
AXES = 'xyz'


class SceneError(ValueError):
    """A task the animation has no drawing for: one line."""


@dataclass(frozen=True)
class View:
    """An orthographic view of the base frame's ``axes`` on a panel of the image (pixels)."""

    axes: tuple[int, int]
    label: str
    left: int
    top: int
    width: int
    height: int
    centre: tuple[float, float] = (0.0, 0.0)
    scale: float = 1.0
    """Pixels per metre."""

    def fitted(self, centre: tuple[float, float], scale: float) -> View:
        """The view centred on ``centre`` (metres, its two axes) at ``scale``."""
        return replace(self, centre=centre, scale=scale)

    def project(self, points: Array) -> Array:
        """``(..., 3)`` base-frame points to ``(..., 2)`` pixels (``u`` right, ``v`` down)."""
        p = np.asarray(points, dtype=float)
        u = self.left + self.width / 2 + (p[..., self.axes[0]] - self.centre[0]) * self.scale
        v = self.top + self.height / 2 - (p[..., self.axes[1]] - self.centre[1]) * self.scale
        return np.stack([u, v], axis=-1)


@dataclass
class Frame:
    """One shown state (metres): links, joints, the tool point and filled shapes.

    Shapes: ``segments (s, 2, 3)``, ``joints (j, 3)``, ``tool (3,)``,
    ``polygons (p, corners, 3)``.
    """

    segments: Array
    joints: Array
    tool: Array
    polygons: Array = field(default_factory=lambda: np.zeros((0, 4, 3)))

    def points(self) -> Array:
        """Every point of the frame, ``(k, 3)``."""
        return np.concatenate([self.joints.reshape(-1, 3), self.tool.reshape(1, 3),
                               self.segments.reshape(-1, 3), self.polygons.reshape(-1, 3)])


@dataclass
class Scene:
    """The frames, the fixed lines ``(s, 2, 3)`` and the goals ``(log time s, point)``.

    ``planar``: drawn in the x-z plane whatever its extent (the toys).
    """

    frames: list[Frame]
    statics: Array
    goals: list[tuple[float, Array]]
    planar: bool

    def active_goal(self, t: float) -> int | None:
        """The index of the last goal given at or before log time ``t`` (``None``: none yet)."""
        active = None
        for i, (at, _) in enumerate(self.goals):
            if at <= t:
                active = i
        return active

    def extent(self) -> Array:
        """Every point the views must show, ``(k, 3)``."""
        parts = [f.points() for f in self.frames]
        parts += [self.statics.reshape(-1, 3)]
        parts += [p.reshape(1, 3) for _, p in self.goals]
        return np.concatenate(parts)

    def plane(self) -> tuple[int, int] | None:
        """The two axes the scene moves in when it is flat, else ``None``.

        Flat: every point within :data:`FLAT` of the largest extent along one axis (the
        toys always; a planar arm such as the double pendulum). The axes keep their order,
        so ``z`` stays up.
        """
        if self.planar:
            return (0, 2)
        extent = np.ptp(self.extent(), axis=0)
        thin = int(np.argmin(extent))
        if extent[thin] > FLAT * max(float(extent.max()), 1e-9):
            return None
        first, second = (a for a in range(3) if a != thin)
        return (first, second)

    def layout(self, width: int, height: int, top: int) -> list[View]:
        """The views below a caption of ``top`` pixels: front and top, or the plane alone."""
        plane = self.plane()
        if plane is not None:
            label = f'{AXES[plane[0]]} right, {AXES[plane[1]]} up'
            return [View(plane, label, 0, top, width, height - top)]
        half = width // 2
        return [View((0, 2), 'front (x right, z up)', 0, top, half, height - top),
                View((0, 1), 'top (x right, y up)', half, top, width - half, height - top)]


def _arm_frame(task: Task, q: Array) -> Frame:
    from i2c_ros.tasks.robots.kinematics import arm_of, frame_pose, joint_origins

    arm = arm_of(task)
    origins = joint_origins(task, q)
    base = np.zeros(3)
    segments = [(base if parent < 0 else origins[parent], origins[j])
                for j, parent in enumerate(arm.parents[:len(origins)])]
    tool = origins[-1]
    if arm.joint >= 0:
        tool = frame_pose(task, q)[0]
        segments.append((origins[arm.joint], tool))
    return Frame(np.array(segments), origins, tool)


def _pole_tip(base: Array, theta: float, length: float) -> Array:
    return base + length * np.array([math.sin(theta), 0.0, math.cos(theta)])


def _pendulum_frame(task: Task, q: Array) -> Frame:
    pivot = np.zeros(3)
    tip = _pole_tip(pivot, float(q[0]), PENDULUM_LENGTH)
    return Frame(np.array([(pivot, tip)]), pivot.reshape(1, 3), tip)


def _cart_frame(task: Task, q: Array) -> Frame:
    cart = np.array([float(q[0]), 0.0, 0.0])
    tip = _pole_tip(cart, float(q[1]), POLE_LENGTH)
    w, h = CART_SIZE[0] / 2, CART_SIZE[1] / 2
    box = cart + np.array([[-w, 0, -h], [w, 0, -h], [w, 0, h], [-w, 0, h]])
    return Frame(np.array([(cart, tip)]), cart.reshape(1, 3), tip, box[None])


def _goal_point(task: Task, goal: Mapping[str, Any], at: Callable[[Array], Array]) -> Array | None:
    """A recorded goal's point (module docstring); ``None`` for one without a place."""
    if goal.get('kind') == 'pose' and goal.get('position') is not None:
        return np.asarray(goal['position'], dtype=float)
    joints = goal.get('joints') or {}
    if goal.get('kind') != 'joints' or not joints:
        return None
    names = list(task.joint_names)
    q = np.array(task.x0[:len(names)], dtype=float)
    for name, value in joints.items():
        if name in names:
            q[names.index(name)] = float(value)
    return at(q)


def _goals(task: Task, goals: Sequence[Mapping[str, Any]],
           at: Callable[[Array], Array]) -> list[tuple[float, Array]]:
    out = []
    for goal in goals:
        point = _goal_point(task, goal, at)
        if point is not None and np.all(np.isfinite(point)):
            out.append((float(goal.get('time_s') or 0.0), point))
    index = task.target_position_index
    if not out and task.arm is not None and index is not None:
        out.append((-math.inf, np.asarray(task.z_target[index:index + 3], dtype=float)))
    return out


def scene_of(task: Task, states: Array, goals: Sequence[Mapping[str, Any]] = ()) -> Scene:
    """The scene of ``states`` (``(k, nx)``, one per frame) of ``task`` with its ``goals``."""
    n = len(task.joint_names)
    if task.arm is not None:
        frames = [_arm_frame(task, x[:n]) for x in states]
        return Scene(frames, np.zeros((0, 2, 3)),
                     _goals(task, goals, lambda q: _arm_frame(task, q).tool), False)
    if task.name == 'pendulum' and task.nx == 2:
        frames = [_pendulum_frame(task, x[:1]) for x in states]
        upright = np.array([[[0.0, 0.0, 0.0], [0.0, 0.0, 1.15 * PENDULUM_LENGTH]]])
        return Scene(frames, upright,
                     _goals(task, goals, lambda q: _pendulum_frame(task, q).tool), True)
    if task.name == 'cartpole' and task.nx == 4:
        frames = [_cart_frame(task, x[:2]) for x in states]
        lo, hi = float(states[:, 0].min()) - 0.5, float(states[:, 0].max()) + 0.5
        z = -CART_SIZE[1] / 2
        rail = np.array([[[lo, 0.0, z], [hi, 0.0, z]]])
        return Scene(frames, rail, _goals(task, goals, lambda q: np.array([q[0], 0.0, 0.0])),
                     True)
    raise SceneError(f'no drawing for task {task.name!r} (URDF tasks, the pendulum and the '
                     'cart-pole have one)')


__all__ = ['CART_SIZE', 'Frame', 'PENDULUM_LENGTH', 'POLE_LENGTH', 'Scene', 'SceneError',
           'View', 'scene_of']
