"""A robot from an MJCF file: Pinocchio's MJCF parser for the bodies, the motors read here.

:func:`load_mjcf` builds the planner's robot (:class:`~.description.Robot`, method section
7) from a MuJoCo model file, so a user whose robot is an MJCF plans with the same file the
MuJoCo plant compiles. Pinocchio's ``buildModelFromMJCF`` reads the kinematic tree (body
orientations in any of MJCF's forms, angles in degrees or radians), the inertias, the
joints' ranges, damping, armature and ``frictionloss`` (defaults classes included); the
gravity of ``<option>``, which it ignores, is read here. From there the model is a
Pinocchio model like a URDF's and goes the same way (the CasADi expressions, the
generated C code, Pinocchio's Python API).

Pinocchio ignores ``<actuator>``, so the motors are read from the XML here, defaults
classes (``<default class>``, a body's ``childclass``) resolved as MuJoCo does:

- the **actuated joints** are the ``joint`` of each ``<motor>``; every joint the task
  plans needs one (a joint without a motor must be locked, ``locked_joints``);
- each motor's **effort limit** (N m, or N on a slide) is the smallest of its
  ``ctrlrange`` times ``|gear|``, its ``forcerange`` and its joint's
  ``actuatorfrcrange``, where each is limited (``*limited="true"``, or a range given under
  ``autolimits``); a range must contain 0 and the limit is its smaller side (the
  planner's inputs lie in ``[-u_max, u_max]``); a motor with none needs ``u_max``.

Refused with one line, as nothing in the planner's model maps them: free and ball joints
(a floating base), tendons, equality constraints, actuators other than ``<motor>`` (a
position or velocity servo, a muscle, ``<general>``), a body with several joints, a
motor on anything but one joint, two motors on one joint, joint springs (``stiffness``),
and ``<include>`` (the file must be self-contained). Not read: contacts and geometry
(the planner has no contacts; the plant keeps the file's), ``springref``, ``<option>``
beyond gravity.
"""
from __future__ import annotations

import os
import xml.etree.ElementTree as ElementTree
from collections.abc import Iterator
from dataclasses import replace

import numpy as np

from i2c_ros.tasks.robots.description import Robot, describe, first_line, pinocchio
from i2c_ros.tasks.validation import TaskError

Element = ElementTree.Element
Attributes = dict[str, str]
Defaults = dict[str, dict[str, Attributes]]
ACTUATOR_TAGS = ('motor', 'general', 'position', 'velocity', 'intvelocity', 'damper',
                 'cylinder', 'muscle', 'adhesion', 'plugin')
"""MJCF's actuator elements; only ``motor`` (a torque on its transmission) is taken."""
TRANSMISSIONS = ('joint', 'jointinparent', 'tendon', 'site', 'body', 'slidersite',
                 'cranksite')
"""The attributes that name an actuator's transmission; only ``joint`` is taken."""
_MAIN = 'main'


def _default_classes(root: Element) -> Defaults:
    """Each defaults class's attributes by element tag, inherited from its parent class.

    The top ``<default>`` is class ``main``; an actuator default (``<motor>``,
    ``<general>``, ...) sets the attributes shared by every actuator type, stored as
    ``actuator``.
    """
    classes: Defaults = {_MAIN: {}}

    def visit(node: Element, name: str, inherited: dict[str, Attributes]) -> None:
        own = {tag: dict(attributes) for tag, attributes in inherited.items()}
        for child in node:
            if child.tag == 'default':
                continue
            tag = 'actuator' if child.tag in ACTUATOR_TAGS else child.tag
            own.setdefault(tag, {}).update(child.attrib)
        classes[name] = own
        for child in node.findall('default'):
            visit(child, child.get('class', _MAIN), own)

    for top in root.findall('default'):
        visit(top, top.get('class', _MAIN), {})
    return classes


def _with_classes(root: Element) -> Iterator[tuple[Element, str]]:
    """Every element under ``<worldbody>`` with the defaults class that applies to it."""

    def walk(node: Element, inherited: str) -> Iterator[tuple[Element, str]]:
        for child in node:
            cls = child.get('class', inherited)
            yield child, cls
            walk_class = child.get('childclass', inherited) if child.tag == 'body' \
                else inherited
            yield from walk(child, walk_class)

    for world in root.findall('worldbody'):
        yield from walk(world, _MAIN)


def _attributes(element: Element, tag: str, cls: str, defaults: Defaults) -> Attributes:
    """The element's attributes over its defaults class's for ``tag``."""
    merged = dict(defaults.get(cls, defaults[_MAIN]).get(tag, {}))
    merged.update(element.attrib)
    return merged


def _numbers(text: str, label: str) -> list[float]:
    try:
        return [float(v) for v in text.split()]
    except ValueError:
        raise TaskError(f'{label}: {text!r} is not a list of numbers') from None


def _limit(attributes: Attributes, prefix: str, autolimits: bool, label: str) -> float:
    """The symmetric limit of range ``{prefix}range`` if it is limited (module docstring)."""
    limited = attributes.get(f'{prefix}limited', 'auto')
    text = attributes.get(f'{prefix}range')
    if limited == 'false' or text is None or (limited == 'auto' and not autolimits):
        return float(np.inf)
    values = _numbers(text, label)
    if len(values) != 2 or not values[0] < 0.0 < values[1]:
        raise TaskError(f'{label}: {prefix}range {text!r} does not contain 0 inside it; the '
                        'planner takes inputs in [-u_max, u_max]')
    return float(min(-values[0], values[1]))


def _refuse_unmapped(root: Element, label: str) -> None:
    """One :class:`TaskError` line for the first part nothing in the planner maps."""
    if root.tag != 'mujoco':
        raise TaskError(f'{label} is not an MJCF file (its root is <{root.tag}>, not <mujoco>)')
    if root.find('.//include') is not None:
        raise TaskError(f'{label}: <include> is not read; give one file with the included '
                        'parts in it')
    for kind in ('tendon', 'equality'):
        for section in root.findall(kind):
            if len(section):
                name = section[0].get('name', section[0].tag)
                raise TaskError(f'{label}: {kind} {name!r}: MJCF tasks map no {kind} '
                                'constraints (the planner plans joints and joint motors)')
    if root.find('.//freejoint') is not None:
        raise TaskError(f'{label}: a <freejoint>: MJCF tasks take hinge and slide joints '
                        'on a fixed base')
    for body in root.iter('body'):
        if len(body.findall('joint')) > 1:
            raise TaskError(f'{label}: body {body.get("name", "")!r} has several joints; MJCF '
                            'tasks take one joint per body (Pinocchio would join them)')


def _joints(root: Element, defaults: Defaults, autolimits: bool, label: str
            ) -> dict[str, float]:
    """Each named joint's ``actuatorfrcrange`` limit; free, ball and sprung joints refused."""
    limits: dict[str, float] = {}
    for element, cls in _with_classes(root):
        if element.tag != 'joint':
            continue
        attributes = _attributes(element, 'joint', cls, defaults)
        name = attributes.get('name', '')
        kind = attributes.get('type', 'hinge')
        if kind not in ('hinge', 'slide'):
            raise TaskError(f'{label}: joint {name!r} is a {kind} joint; MJCF tasks take hinge '
                            'and slide joints on a fixed base')
        if any(_numbers(attributes.get('stiffness', '0'), label)):
            raise TaskError(f'{label}: joint {name!r} has a spring (stiffness); the '
                            "planner's model has none")
        limits[name] = _limit(attributes, 'actuatorfrc', autolimits,
                              f'{label}: joint {name!r}')
    return limits


def motor_limits(root: Element, label: str) -> dict[str, float]:
    """Each motor's joint and effort limit (module docstring), in the file's order."""
    defaults = _default_classes(root)
    compiler = root.find('compiler')
    autolimits = compiler is None or compiler.get('autolimits', 'true') != 'false'
    joints = _joints(root, defaults, autolimits, label)
    motors: dict[str, float] = {}
    for section in root.findall('actuator'):
        for element in section:
            cls = element.get('class', _MAIN)
            attributes = _attributes(element, 'actuator', cls, defaults)
            name = attributes.get('name', element.tag)
            if element.tag != 'motor':
                raise TaskError(f'{label}: actuator {name!r} is a <{element.tag}>; MJCF tasks '
                                'take <motor> actuators (a torque on one joint)')
            given = [t for t in TRANSMISSIONS if t in attributes]
            if given != ['joint']:
                raise TaskError(f'{label}: motor {name!r} drives {given or "nothing"}; MJCF '
                                'tasks take motors on one joint (joint="...")')
            joint = attributes['joint']
            if joint not in joints:
                raise TaskError(f'{label}: motor {name!r} names no joint of the file: {joint!r}')
            if joint in motors:
                raise TaskError(f'{label}: joint {joint!r} has two motors')
            gear = abs(_numbers(attributes.get('gear', '1'), label)[0])
            here = f'{label}: motor {name!r}'
            motors[joint] = min(gear * _limit(attributes, 'ctrl', autolimits, here),
                                _limit(attributes, 'force', autolimits, here), joints[joint])
    return motors


def gravity(root: Element, label: str) -> np.ndarray:
    """``<option gravity>`` (MuJoCo's default ``0 0 -9.81``), which Pinocchio's parser ignores."""
    option = root.find('option')
    text = '0 0 -9.81' if option is None else option.get('gravity', '0 0 -9.81')
    values = np.array(_numbers(text, f'{label}: gravity'))
    if values.shape != (3,) or not np.all(np.isfinite(values)):
        raise TaskError(f'{label}: gravity {text!r} is not three numbers')
    return values


def _read(path: str) -> tuple[Element, str]:
    """The parsed file and its short name; a missing or malformed file is one line."""
    if not isinstance(path, str) or not os.path.isfile(path):
        raise TaskError(f'no MJCF file {path!r}')
    label = os.path.basename(path)
    try:
        return ElementTree.parse(path).getroot(), label
    except (OSError, ElementTree.ParseError) as error:
        raise TaskError(f'{label} is not readable MJCF: {first_line(error)}') from None


def load_mjcf(path: str) -> Robot:
    """The robot of MJCF file ``path`` (module docstring); every failure one line.

    The motors' effort limits become the Pinocchio model's ``effortLimit`` (0, none, as a
    URDF's default, on a joint without a motor or a motor without a limit), so they
    survive locking joints (:meth:`~.description.Robot.lock`); :attr:`Robot.motors` names
    the motors' joints and :attr:`Robot.mjcf` is the file.
    """
    root, label = _read(path)
    _refuse_unmapped(root, label)
    motors = motor_limits(root, label)
    pin = pinocchio()
    try:
        model = pin.buildModelFromMJCF(os.path.abspath(path))
    except Exception as error:  # noqa: BLE001 - the MJCF parser raises several types
        raise TaskError(f'Pinocchio cannot read {label}: {first_line(error)}') from None
    if model.njoints < 2:
        raise TaskError(f'{label}: the MJCF has no moving joint')
    names = [str(n) for n in list(model.names)[1:]]
    idx_v = [int(model.joints[j].idx_v) for j in range(1, model.njoints)]
    effort = np.array(model.effortLimit, dtype=float)
    effort[idx_v] = [motors[n] if np.isfinite(motors.get(n, np.inf)) else 0.0 for n in names]
    model.effortLimit = effort
    model.gravity.linear = gravity(root, label)
    armature = dict(zip(names, np.array(model.armature)[idx_v]))
    robot = describe(model, '', label, armature, mjcf=os.path.abspath(path))
    return replace(robot, motors=tuple(n for n in names if n in motors))


__all__ = ['ACTUATOR_TAGS', 'TRANSMISSIONS', 'gravity', 'load_mjcf', 'motor_limits']
