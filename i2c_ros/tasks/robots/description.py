"""A robot from URDF, read by Pinocchio: joints, placements, inertias, limits (method section 7).

:func:`load_robot` takes a URDF file, the URDF text itself (what ``robot_description``
holds, as robot_state_publisher and ros2_control use it) or an example-robot-data name,
builds the fixed-base Pinocchio model and extracts what the task needs: the joints in
Pinocchio's order (the state is their positions, then their velocities), each joint's
type, axis and placement in its parent, the bodies' inertial parameters, the URDF's
position limits (none where the URDF gives ``lower >= upper``, as its defaults of 0 do),
effort limits, damping and friction, the armature (:func:`urdf_armature`) and gravity.
Joints the task cannot state as one angle or one length (floating, planar, spherical) are
refused with one line; a mimic joint is an independent joint, as Pinocchio reads it by
default.

:meth:`Robot.lock` holds some joints at fixed positions (Pinocchio's
``buildReducedModel``): their bodies become rigid parts of their parents' bodies, so a
gripper, a torso or a head leaves the state while its mass and its frames stay. The
locked joints and their positions are kept on the :class:`Robot`.
"""
from __future__ import annotations

import hashlib
import os
import re
import xml.etree.ElementTree as ElementTree
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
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
_FRAME_PREFERENCE = {'BODY': 0, 'OP_FRAME': 1, 'FIXED_JOINT': 2, 'JOINT': 3}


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
    (Pinocchio's ``Inertia.toDynamicParameters``). ``armature`` is each joint's reflected
    rotor inertia from the URDF (zero where it gives none); ``urdf_joints`` are all the
    URDF's moving joints, ``locked_joints`` those held at ``locked_positions``
    (:meth:`lock`), both in Pinocchio's order of the URDF. A robot read from an MJCF file
    (:mod:`.mjcf`) has ``urdf`` empty, ``mjcf`` the file's absolute path and ``motors``
    the joints its motors drive.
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
    armature: Array = field(default_factory=lambda: np.zeros(0))
    urdf_joints: tuple[str, ...] = ()
    locked_joints: tuple[str, ...] = ()
    locked_positions: Array = field(default_factory=lambda: np.zeros(0))
    digest: str = field(default='')
    mjcf: str = ''
    motors: tuple[str, ...] = ()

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

    def lock(self, positions: Mapping[str, float]) -> Robot:
        """The robot with the joints of ``positions`` held at those positions.

        Pinocchio's ``buildReducedModel``: each locked joint's body is welded to its
        parent's at the given position, its frames stay (now on the parent joint). A
        position must lie within the joint's URDF limits; at least one joint stays free.
        Every failure is one :class:`TaskError` line.
        """
        if not positions:
            return self
        unknown = [name for name in positions if name not in self.joint_names]
        if unknown:
            raise TaskError(f'{self.source}: cannot lock {unknown}: not joints of '
                            f'{list(self.joint_names)}')
        if len(positions) >= self.nj:
            raise TaskError(f'{self.source}: locking {list(positions)} leaves no joint to plan')
        q = np.clip(np.zeros(self.nj), self.lower, self.upper)
        for name, value in positions.items():
            i = self.joint_names.index(name)
            position = float(value)
            if not (np.isfinite(position) and self.lower[i] <= position <= self.upper[i]):
                raise TaskError(f'{self.source}: locked position {value!r} of {name} is not in '
                                f'its limits [{self.lower[i]:g}, {self.upper[i]:g}]')
            q[i] = position
        pin = pinocchio()
        ids = [self.joint_names.index(name) + 1 for name in positions]
        reduced = pin.buildReducedModel(self.model, sorted(ids), self.pinocchio_q(q))
        locked = dict(zip(self.locked_joints, self.locked_positions))
        locked.update((name, q[self.joint_names.index(name)]) for name in positions)
        order = [n for n in self.urdf_joints if n in locked]
        armature = dict(zip(self.joint_names, self.armature))
        return replace(describe(reduced, self.urdf, self.source, armature, self.urdf_joints,
                                tuple(order), np.array([locked[n] for n in order]), self.mjcf),
                       motors=self.motors)

    def frame(self, name: str) -> tuple[int, Array, Array]:
        """``(joint index, R, t)`` of the frame ``name`` in its parent joint (``-1``: base).

        A URDF link and the fixed joint into it may share a name (two Pinocchio frames at
        one placement): the link's (body) frame is taken, then an operational frame.
        """
        model = self.model
        matches = [f for f in model.frames if f.name == name]
        if not matches:
            names = ', '.join(f.name for f in model.frames)
            raise TaskError(f'{self.source}: no frame {name!r}; frames: {names}')
        frame = min(matches, key=lambda f: _FRAME_PREFERENCE.get(str(f.type), 9))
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


def first_line(error: BaseException) -> str:
    """The first non-blank line of a parser's error message."""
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


def _strip_prefixes(text: str) -> str:
    """XML text without namespace prefixes on tags and attributes (``drake:x`` -> ``x``)."""
    text = re.sub(r'<(/?)[A-Za-z_][\w.-]*:', r'<\1', text)
    return re.sub(r'\s[A-Za-z_][\w.-]*:([A-Za-z_][\w.-]*\s*=)', r' \1', text)


def urdf_armature(urdf: str) -> dict[str, float]:
    """The armature (reflected rotor inertia) the URDF text gives, by joint name.

    Pinocchio's URDF parser reads none. Two spellings are read here: a ``<dynamics
    armature="...">`` attribute of the joint (outside the URDF standard, written by some
    exporters) and Drake's transmission extension, a ``<transmission>`` naming the
    ``<joint>`` whose ``<actuator>`` holds ``<drake:rotor_inertia value="...">`` and
    ``<drake:gear_ratio value="...">`` (armature ``rotor_inertia gear_ratio^2``). Joints
    with neither are absent; text that is not well-formed XML gives none.
    """
    try:
        root = ElementTree.fromstring(_strip_prefixes(urdf))
    except ElementTree.ParseError:
        return {}
    found: dict[str, float] = {}
    for joint in root.iter('joint'):
        dynamics = joint.find('dynamics')
        if joint.get('name') and dynamics is not None and dynamics.get('armature'):
            found[str(joint.get('name'))] = float(str(dynamics.get('armature')))
    for transmission in root.iter('transmission'):
        named, actuator = transmission.find('joint'), transmission.find('actuator')
        if named is None or actuator is None or not named.get('name'):
            continue
        rotor, gear = actuator.find('rotor_inertia'), actuator.find('gear_ratio')
        if rotor is not None and rotor.get('value'):
            ratio = float(str(gear.get('value'))) if gear is not None and gear.get('value') \
                else 1.0
            found[str(named.get('name'))] = float(str(rotor.get('value'))) * ratio ** 2
    return found


def describe(model: Any, urdf: str, label: str, armature: Mapping[str, float],
             urdf_joints: Sequence[str] = (), locked_joints: Sequence[str] = (),
             locked_positions: Array | None = None, mjcf: str = '') -> Robot:
    """The :class:`Robot` of a Pinocchio model built from ``urdf`` (or MJCF file ``mjcf``)."""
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
    unlimited = ~(lower < upper)  # URDF limits left at their default, lower = upper = 0
    lower[unlimited], upper[unlimited] = -np.inf, np.inf
    positions = np.zeros(0) if locked_positions is None else np.asarray(locked_positions, float)
    key = urdf + mjcf + ''.join(f'|{n}={p!r}' for n, p in zip(locked_joints, positions))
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
        armature=np.array([float(armature.get(n, 0.0)) for n in names]),
        urdf_joints=tuple(urdf_joints) or names, locked_joints=tuple(locked_joints),
        locked_positions=positions, mjcf=mjcf,
        digest=hashlib.sha256(key.encode()).hexdigest())


def load_robot(source: str) -> Robot:
    """Read a robot (module docstring); every failure is one :class:`TaskError` line."""
    if not isinstance(source, str) or not source.strip():
        raise TaskError(f'a robot is a URDF file, URDF text or robot name, got {source!r}')
    pin = pinocchio()
    urdf, label = _read_source(source)
    try:
        model = pin.buildModelFromXML(urdf)
    except Exception as error:  # noqa: BLE001 - the URDF parser raises several types
        raise TaskError(f'{label} is not a valid URDF: {first_line(error)}') from None
    if model.njoints < 2:
        raise TaskError(f'{label}: the URDF has no moving joint')
    names = [str(n) for n in list(model.names)[1:]]
    armature = dict(zip(names, np.array(model.armature)[
        [int(model.joints[j].idx_v) for j in range(1, model.njoints)]]))
    armature.update(urdf_armature(urdf))
    return describe(model, urdf, label, armature)
