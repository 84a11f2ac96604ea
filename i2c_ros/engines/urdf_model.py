"""A URDF task's robot as a MuJoCo model (``mujoco.MjSpec``), from the planner's own URDF.

The planner plans with the URDF of :attr:`Task.arm` (:mod:`i2c_ros.tasks.robots`); the
plant is compiled by MuJoCo's URDF parser from that same text, so bodies, joints and
inertias come from one file. What the parser does not carry is set from the task:

- **geometry**: dynamics need none (the URDF's ``<inertial>`` give the masses). Visual
  elements are dropped (``discardvisual``); a collision mesh stays where its file is
  found and MuJoCo can load it (STL, OBJ, MSH; ``package://`` looked up in
  example-robot-data and ``AMENT_PREFIX_PATH``), else it is dropped, and one line
  (:attr:`UrdfModel.note`) says how many. Contacts are off: the planner's model has none.
- **joints**: damping, Coulomb friction (``frictionloss``, MuJoCo's exact friction
  where the planner smooths it by ``tanh(v / friction_eps)``) and armature of each
  planned joint, as the task's model has them (its parameter vector, so ``damping``,
  ``friction`` and ``armature`` task arguments count); no actuator force limit on the
  joint (the motors' control range does it). URDF limits with ``lower >= upper`` (its
  default of 0, 0: none) are removed as the planner reads them; others stay as joint
  stops, which the planner's step does not have (a physics engine's joint end).
- **locked joints** (:attr:`Task.locked_joints`) are removed and their bodies welded
  to their parents at the locked positions, as Pinocchio's ``buildReducedModel`` does
  for the planner.
- **motors**: one torque (force) motor per actuated joint, gear 1, control range the
  task's input limits (``u_min``, ``u_max``), in the order of :attr:`Task.actuated_joints`.
- **gravity**: the URDF task's (Pinocchio's, ``-9.81`` along ``z``).
"""
from __future__ import annotations

import os
import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass
from typing import Any

import numpy as np

from i2c_ros.engines.mujoco_import import PlantError, first_line, mujoco
from i2c_ros.tasks.robots.symbolic import Layout
from i2c_ros.tasks.task import Task

LOADABLE_MESHES = ('.stl', '.obj', '.msh')
"""Mesh files MuJoCo reads (COLLADA ``.dae``, common in URDFs, is not among them)."""


@dataclass(frozen=True)
class UrdfModel:
    """The MuJoCo spec of a URDF task and the line saying what geometry was dropped."""

    spec: Any
    note: str


def joint_parameters(task: Task) -> dict[str, np.ndarray]:
    """``damping``, ``friction`` and ``armature`` of the planned joints in the task's model."""
    params = task.compiled.params if task.compiled is not None else \
        getattr(getattr(task.dynamics, '__self__', None), 'p', None)
    if params is None:
        raise PlantError(f'{task.name}: the task carries no robot parameters for a MuJoCo plant')
    layout = Layout(len(task.joint_names), task.nu)
    p = np.asarray(params, dtype=float)
    return {'damping': p[layout.damping], 'friction': p[layout.friction],
            'armature': p[layout.armature]}


def _package_roots() -> list[str]:
    """Folders that hold ROS packages: example-robot-data's share folder, the ament prefixes."""
    roots = [os.path.join(prefix, 'share')
             for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if prefix]
    try:
        from example_robot_data.robots_loader import getModelPath  # type: ignore[import-untyped]
    except ImportError:
        return roots
    robots = getModelPath('ur_description/urdf/ur5_robot.urdf')
    return [os.path.dirname(os.path.normpath(os.path.dirname(robots)))] + roots


def resolve_mesh(filename: str, base: str, roots: list[str]) -> str | None:
    """The absolute path of a mesh MuJoCo can load, or None (not found, or not loadable)."""
    if not filename.lower().endswith(LOADABLE_MESHES):
        return None
    if filename.startswith('package://'):
        candidates = [os.path.join(root, filename[len('package://'):]) for root in roots]
    elif filename.startswith('file://'):
        candidates = [filename[len('file://'):]]
    else:
        candidates = [os.path.join(base, filename)] if base else [filename]
    return next((os.path.abspath(c) for c in candidates if os.path.isfile(c)), None)


def _prepare(urdf: str, base: str) -> tuple[str, int]:
    """The URDF text for MuJoCo and the number of collision meshes dropped (module docstring)."""
    try:
        root = ElementTree.fromstring(urdf)
    except ElementTree.ParseError as error:
        raise PlantError(f'the URDF is not well-formed XML: {first_line(error)}') from None
    roots, dropped = _package_roots(), 0
    for link in root.iter('link'):
        for visual in link.findall('visual'):
            link.remove(visual)
        for collision in link.findall('collision'):
            mesh = collision.find('geometry/mesh')
            if mesh is None:
                continue
            path = resolve_mesh(mesh.get('filename', ''), base, roots)
            if path is None:
                link.remove(collision)
                dropped += 1
            else:
                mesh.set('filename', path)
    for limit in root.iter('limit'):
        lower, upper = limit.get('lower'), limit.get('upper')
        if lower is not None and upper is not None and not float(lower) < float(upper):
            del limit.attrib['lower'], limit.attrib['upper']
    extension = ElementTree.SubElement(root, 'mujoco')
    ElementTree.SubElement(extension, 'compiler', strippath='false', discardvisual='true',
                           fusestatic='false')
    return ElementTree.tostring(root, encoding='unicode'), dropped


def _joint(spec: Any, name: str) -> Any:
    joint = spec.joint(name)
    if joint is None:
        raise PlantError(f'MuJoCo read no joint {name!r} from the URDF')
    return joint


def lock_joint(mj: Any, spec: Any, name: str, position: float) -> None:
    """Remove joint ``name``, its body welded to the parent at ``position`` (rad or m)."""
    joint = _joint(spec, name)
    body = joint.parent
    quat, axis, anchor = np.array(body.quat, float), np.array(joint.axis, float), \
        np.array(joint.pos, float)
    axis = axis / np.linalg.norm(axis)
    turn = np.zeros(4)
    shift = np.zeros(3)
    if joint.type == mj.mjtJoint.mjJNT_HINGE:
        mj.mju_axisAngle2Quat(turn, axis, float(position))
        rotated = np.zeros(3)
        mj.mju_rotVecQuat(rotated, anchor, turn)
        shift = anchor - rotated
    elif joint.type == mj.mjtJoint.mjJNT_SLIDE:
        turn[0], shift = 1.0, axis * float(position)
    else:
        raise PlantError(f'cannot lock joint {name!r}: not a hinge or a slide in MuJoCo')
    offset, new_quat = np.zeros(3), np.zeros(4)
    mj.mju_rotVecQuat(offset, shift, quat / np.linalg.norm(quat))
    mj.mju_mulQuat(new_quat, quat, turn)
    body.pos = np.array(body.pos, float) + offset
    body.quat = new_quat
    spec.delete(joint)


def set_joints(mj: Any, spec: Any, task: Task) -> None:
    """Damping, friction, armature and no force limit on the planned joints (the task's)."""
    values = joint_parameters(task)
    for i, name in enumerate(task.joint_names):
        joint = _joint(spec, name)
        damping = np.zeros(np.size(joint.damping))
        damping[0] = values['damping'][i]
        joint.damping = damping if damping.size > 1 else float(damping[0])
        joint.frictionloss = float(values['friction'][i])
        joint.armature = float(values['armature'][i])
        joint.actfrclimited = mj.mjtLimited.mjLIMITED_FALSE


def _add_motors(mj: Any, spec: Any, task: Task) -> None:
    """One torque motor per actuated joint, its control range the task's input limits."""
    for i, name in enumerate(task.actuated_joints):
        motor = spec.add_actuator()
        motor.name, motor.target = f'{name}_motor', name
        motor.trntype = mj.mjtTrn.mjTRN_JOINT
        motor.set_to_motor()
        motor.ctrllimited = mj.mjtLimited.mjLIMITED_TRUE
        motor.ctrlrange = [float(task.u_min[i]), float(task.u_max[i])]


def urdf_model(task: Task) -> UrdfModel:
    """The MuJoCo spec of URDF task ``task`` (module docstring); failures one line."""
    robot = getattr(task.arm, 'robot', None)
    if robot is None:
        raise PlantError(f'task {task.name!r} has no URDF robot (only URDF tasks, the '
                         'pendulum and the cart-pole have a MuJoCo plant)')
    mj = mujoco()
    base = os.path.dirname(robot.source) if os.path.isfile(robot.source) else ''
    text, dropped = _prepare(robot.urdf, base)
    try:
        spec = mj.MjSpec.from_string(text)
    except Exception as error:  # noqa: BLE001 - MuJoCo's parser raises several types
        raise PlantError(f'MuJoCo cannot read the URDF of {task.name}: {first_line(error)}'
                         ) from None
    for name, position in zip(task.locked_joints, task.locked_positions):
        lock_joint(mj, spec, name, position)
    set_joints(mj, spec, task)
    _add_motors(mj, spec, task)
    spec.option.gravity = np.asarray(robot.gravity, dtype=float)
    spec.option.disableflags |= int(mj.mjtDisableBit.mjDSBL_CONTACT)
    note = '' if not dropped else (
        f'{task.name}: dropped {dropped} collision meshes MuJoCo cannot load (not found, '
        f'or not {"/".join(e[1:].upper() for e in LOADABLE_MESHES)}); the dynamics use the '
        'URDF inertials')
    return UrdfModel(spec, note)


__all__ = ['LOADABLE_MESHES', 'UrdfModel', 'joint_parameters', 'lock_joint', 'resolve_mesh',
           'set_joints', 'urdf_model']
