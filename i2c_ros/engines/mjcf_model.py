"""An MJCF task's robot as a MuJoCo model (``mujoco.MjSpec``), from the planner's own file.

A task built from an MJCF file (:mod:`i2c_ros.tasks.robots.mjcf`) plans with what
Pinocchio reads from that file; the plant compiles the same file with MuJoCo, its bodies,
joints, geometry, contacts and options as written. Three things are set from the task, so
that the two models take the same input and hold the same joints:

- **motors**: each motor on a planned joint takes the task's input in its own units,
  a torque (force): gear 1 and control range ``[u_min, u_max]`` of the task (which are
  the file's ``ctrlrange`` times gear, ``forcerange`` or ``actuatorfrcrange``, or the
  ``u_max`` given). Its ``forcerange`` stays.
- **joints**: damping, ``frictionloss`` and armature of the planned joints as the task's
  model has them (the file's, unless the task arguments change them), as for URDF tasks
  (:func:`~.urdf_model.set_joints`).
- **locked joints** (:attr:`Task.locked_joints`) are removed with their motors, their
  bodies welded to their parents at the locked positions, as Pinocchio's
  ``buildReducedModel`` does for the planner.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from i2c_ros.engines.mujoco_import import PlantError, first_line, mujoco
from i2c_ros.engines.toys import mjcf_spec
from i2c_ros.engines.urdf_model import lock_joint, set_joints
from i2c_ros.tasks.task import Task

_GEAR_ONE = (1.0, 0.0, 0.0, 0.0, 0.0, 0.0)


def mjcf_path(task: Task) -> str:
    """The MJCF file a task was built from, or ``''``."""
    return str(getattr(getattr(task.arm, 'robot', None), 'mjcf', '') or '')


def _motors(mj: Any, spec: Any, task: Task) -> None:
    """The motors in the task's units, those of locked joints removed (module docstring)."""
    locked = set(task.locked_joints)
    for motor in list(spec.actuators):
        if motor.target in locked:
            spec.delete(motor)
            continue
        if motor.target not in task.actuated_joints:
            raise PlantError(f'{task.name}: the MJCF has a motor on {motor.target!r}, not an '
                             f'input of the task ({list(task.actuated_joints)})')
        i = task.actuated_joints.index(motor.target)
        motor.gear = np.array(_GEAR_ONE)
        motor.ctrllimited = mj.mjtLimited.mjLIMITED_TRUE
        motor.ctrlrange = [float(task.u_min[i]), float(task.u_max[i])]


def _quaternions(mj: Any, spec: Any, task: Task) -> None:
    """The bodies of locked joints with their orientation as a quaternion.

    :func:`~.urdf_model.lock_joint` turns a body's quaternion; an MJCF body may give its
    orientation as Euler angles, an axis-angle or axes instead, which MuJoCo's compiler
    resolves: the compiled ``body_quat`` is written back.
    """
    try:
        model = spec.compile()
    except Exception as error:  # noqa: BLE001 - MuJoCo's compiler raises several types
        raise PlantError(f'MuJoCo cannot compile the MJCF of {task.name}: '
                         f'{first_line(error)}') from None
    for name in task.locked_joints:
        body = spec.joint(name).parent
        body.quat = np.array(model.body_quat[body.id])
        body.alt.type = mj.mjtOrientation.mjORIENTATION_QUAT


def mjcf_model(task: Task) -> Any:
    """The MuJoCo spec of MJCF task ``task`` (module docstring); failures one line."""
    path = mjcf_path(task)
    if not path:
        raise PlantError(f'task {task.name!r} was not built from an MJCF file')
    mj = mujoco()
    spec = mjcf_spec(path)
    _motors(mj, spec, task)
    if task.locked_joints:
        _quaternions(mj, spec, task)
    for name, position in zip(task.locked_joints, task.locked_positions):
        lock_joint(mj, spec, name, position)
    set_joints(mj, spec, task)
    return spec


__all__ = ['mjcf_model', 'mjcf_path']
