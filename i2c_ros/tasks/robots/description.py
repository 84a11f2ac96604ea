"""A robot from URDF, read by Pinocchio: joints, placements, inertias, limits (method section 7).

:func:`load_robot` takes a URDF file, the URDF text itself (what ``robot_description``
holds, as robot_state_publisher and ros2_control use it) or an example-robot-data name,
builds the fixed-base Pinocchio model and extracts what the task needs: the joints in
Pinocchio's order (the state is their positions, then their velocities), each joint's
type, axis and placement in its parent, the bodies' inertial parameters, the URDF's
effort limits, damping and friction, and gravity. Joints the task cannot state as one
angle or one length (floating, planar, spherical) are refused with one line; a mimic
joint is an independent joint, as Pinocchio reads it by default.
"""
from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from i2c_ros.tasks.validation import TaskError

Array = np.ndarray
_AXES = {'X': (1.0, 0.0, 0.0), 'Y': (0.0, 1.0, 0.0), 'Z': (0.0, 0.0, 1.0)}
_REVOLUTE = {f'JointModelR{a}': a for a in _AXES}
_CONTINUOUS = {f'JointModelRUB{a}': a for a in _AXES}
_PRISMATIC = {f'JointModelP{a}': a for a in _AXES}
_UNALIGNED = {'JointModelRevoluteUnaligned': 'revolute',
              'JointModelRevoluteUnboundedUnaligned': 'continuous',
              'JointModelPrismaticUnaligned': 'prismatic'}


def pinocchio() -> Any:
    """The ``pinocchio`` module, or :class:`TaskError` saying how to install it."""
    try:
        import pinocchio as pin  # type: ignore[import-untyped]
    except ImportError as error:
        raise TaskError(f'URDF tasks need Pinocchio (pip install pin==4.1.0): {error}') from None
    return pin


@dataclass(frozen=True)
class Robot:
    """The parts of a Pinocchio model a URDF task uses (module docstring).

    Joint ``i`` (``0..nj-1``, Pinocchio's joint ``i + 1``) has parent joint
    ``parents[i]`` (``-1``: the fixed base), placement ``(rotations[i], translations[i])``
    in its parent (``p_parent = R p_child + t``), a ``kind`` (``revolute``, ``continuous``
    or ``prismatic``) about or along ``axes[i]`` in its own frame, and its body's
    dynamic parameters ``[m, m c, Ixx, Ixy, Iyy, Ixz, Iyz, Izz]`` about the joint frame
    (Pinocchio's ``Inertia.toDynamicParameters``).
    """

    model: Any
    urdf: str
    source: str
    joint_names: tuple[str, ...]
    kinds: tuple[str, ...]
    axes: Array
    parents: tuple[int, ...]
    rotations: Array
    translations: Array
    inertia: Array
    effort: Array
    damping: Array
    friction: Array
    gravity: Array
    velocity: Array
    lower: Array
    upper: Array
    digest: str = field(default='')

    @property
    def nj(self) -> int:
        """Number of joints (degrees of freedom)."""
        return len(self.joint_names)

    def pinocchio_q(self, q: Array) -> Array:
        """Pinocchio's configuration of joint positions ``q``: continuous joints as cos, sin."""
        parts: list[float] = []
        for i, kind in enumerate(self.kinds):
            if kind == 'continuous':
                parts += [float(np.cos(q[i])), float(np.sin(q[i]))]
            else:
                parts.append(float(q[i]))
        return np.array(parts)

    def frame(self, name: str) -> tuple[int, Array, Array]:
        """``(joint index, R, t)`` of the frame ``name`` in its parent joint (``-1``: base)."""
        model = self.model
        if not model.existFrame(name):
            names = ', '.join(f.name for f in model.frames)
            raise TaskError(f'{self.source}: no frame {name!r}; frames: {names}')
        frame = model.frames[model.getFrameId(name)]
        return (int(frame.parentJoint) - 1, np.array(frame.placement.rotation),
                np.array(frame.placement.translation))


def urdf_text(source: str) -> str:
    """The URDF text of a file, URDF text or example-robot-data name.

    What to publish on ``robot_description`` for that robot.
    """
    return _read_source(source)[0]


def _read_source(source: str) -> tuple[str, str]:
    """``(urdf text, short name for messages)`` from a file, URDF text or robot name."""
    text = source.lstrip()
    if text.startswith('<'):
        return source, 'robot_description'
    if os.path.isfile(source):
        try:
            with open(source, encoding='utf-8') as f:
                return f.read(), os.path.basename(source)
        except OSError as error:
            raise TaskError(f'cannot read URDF {source!r}: {error}') from None
    if source.endswith(('.urdf', '.xacro', '.xml')) or os.sep in source:
        raise TaskError(f'no URDF file {source!r}')
    return _example_robot(source), source


def _example_robot(name: str) -> str:
    """The URDF text of an example-robot-data robot."""
    try:
        from example_robot_data.robots_loader import (  # type: ignore[import-untyped]
            ROBOTS,
            getModelPath,
        )
    except ImportError as error:
        raise TaskError(f'robot {name!r}: robot names need example-robot-data '
                        f'(pip install example-robot-data==5.0.0 '
                        f'example-robot-data-loaders==5.0.0): {error}') from None
    loader = ROBOTS.get(name)
    if loader is None or not getattr(loader, 'urdf_filename', ''):
        raise TaskError(f'unknown robot {name!r}: give a URDF file, URDF text or an '
                        f'example-robot-data name with a URDF (e.g. ur5, double_pendulum)')
    relative = os.path.join(loader.path, loader.urdf_subpath, loader.urdf_filename)
    with open(os.path.join(getModelPath(relative), relative), encoding='utf-8') as f:
        return f.read()


def _first_line(error: BaseException) -> str:
    lines = [line.strip() for line in str(error).splitlines() if line.strip()]
    return lines[0] if lines else type(error).__name__


def _joint_kind(joint: Any, source: str, name: str) -> tuple[str, tuple[float, ...]]:
    short = joint.shortname()
    if short in _REVOLUTE:
        return 'revolute', _AXES[_REVOLUTE[short]]
    if short in _CONTINUOUS:
        return 'continuous', _AXES[_CONTINUOUS[short]]
    if short in _PRISMATIC:
        return 'prismatic', _AXES[_PRISMATIC[short]]
    if short in _UNALIGNED:
        axis = np.asarray(joint.extract().axis, dtype=float)
        return _UNALIGNED[short], tuple(float(a) for a in axis / np.linalg.norm(axis))
    raise TaskError(f'{source}: joint {name!r} is a {short}; URDF tasks take revolute, '
                    'continuous and prismatic joints on a fixed base')


def load_robot(source: str) -> Robot:
    """Read a robot (module docstring); every failure is one :class:`TaskError` line."""
    if not isinstance(source, str) or not source.strip():
        raise TaskError(f'a robot is a URDF file, URDF text or robot name, got {source!r}')
    pin = pinocchio()
    urdf, label = _read_source(source)
    try:
        model = pin.buildModelFromXML(urdf)
    except Exception as error:  # noqa: BLE001 - the URDF parser raises several types
        raise TaskError(f'{label} is not a valid URDF: {_first_line(error)}') from None
    if model.njoints < 2:
        raise TaskError(f'{label}: the URDF has no moving joint')
    kinds, axes, rotations, translations, inertia = [], [], [], [], []
    names = tuple(str(n) for n in list(model.names)[1:])
    for j in range(1, model.njoints):
        kind, axis = _joint_kind(model.joints[j], label, names[j - 1])
        kinds.append(kind)
        axes.append(axis)
        placement = model.jointPlacements[j]
        rotations.append(np.array(placement.rotation))
        translations.append(np.array(placement.translation))
        inertia.append(np.array(model.inertias[j].toDynamicParameters()))
    idx_v = [int(model.joints[j].idx_v) for j in range(1, model.njoints)]
    idx_q = [int(model.joints[j].idx_q) for j in range(1, model.njoints)]
    lower = np.array([model.lowerPositionLimit[i] if k != 'continuous' else -np.inf
                      for i, k in zip(idx_q, kinds)])
    upper = np.array([model.upperPositionLimit[i] if k != 'continuous' else np.inf
                      for i, k in zip(idx_q, kinds)])
    return Robot(
        model=model, urdf=urdf, source=label, joint_names=names, kinds=tuple(kinds),
        axes=np.array(axes), parents=tuple(int(model.parents[j]) - 1
                                           for j in range(1, model.njoints)),
        rotations=np.array(rotations), translations=np.array(translations),
        inertia=np.array(inertia), effort=np.array(model.effortLimit)[idx_v],
        damping=np.array(model.damping)[idx_v], friction=np.array(model.friction)[idx_v],
        gravity=np.array(model.gravity.linear),
        velocity=np.where(np.array(model.velocityLimit)[idx_v] > 0.0,
                          np.array(model.velocityLimit)[idx_v], np.inf), lower=lower, upper=upper,
        digest=hashlib.sha256(urdf.encode()).hexdigest())
