"""Reach tasks for the fixed-base arms of example-robot-data (method sections 1, 7).

:func:`arm_reach` builds, for each arm of :data:`ARMS`, the task of the shipped UR5 reach
(:func:`~.shipped.ur5_reach`: its weights, ``dt = 0.02`` s, ``H = 50``) on that arm: the
tool frame from a bent start posture to a point 0.2 m away, held there under gravity.
Grippers are locked open (``planned_joints``: the arm's joints). These are the robots of
the sweep (:mod:`i2c_ros.evaluation.robot_sweep`) and of the test that fails when one of
them stops planning.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from i2c_ros.tasks.robots.description import load_robot, pinocchio
from i2c_ros.tasks.robots.shipped import UR5_Q0, UR5_WEIGHTS
from i2c_ros.tasks.robots.urdf import urdf_task
from i2c_ros.tasks.task import Task
from i2c_ros.tasks.validation import TaskError

REACH = 0.2  # m from the start of the tool frame


@dataclass(frozen=True)
class Arm:
    """One arm of :data:`ARMS`.

    The robot (a name, or a URDF file under example-robot-data), the tool frame, the start
    posture over every URDF joint, the joints planned (``()``: all), the direction of
    the reach in the base frame and whether the joint-limit features are on (the
    kinova's URDF speeds do not allow its reach in the 1 s horizon: with them it stops
    0.1 m short, docs/results/limits.md).
    """

    robot: str
    frame: str
    q0: tuple[float, ...]
    planned: tuple[str, ...] = ()
    direction: tuple[float, float, float] = (0.0, 1.0, 0.0)
    joint_limits: bool = False


ARMS = {
    # example-robot-data 5.0.0 maps the name 'ur3' to the UR5's URDF: the UR3's file here
    'ur3': Arm('ur_description/urdf/ur3_robot.urdf', 'tool0', UR5_Q0),
    'ur5': Arm('ur5', 'tool0', UR5_Q0),
    'ur10': Arm('ur10', 'tool0', UR5_Q0),
    'panda': Arm('panda', 'panda_hand_tcp', (0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785,
                                               0.02, 0.02),
                 tuple(f'panda_joint{i}' for i in range(1, 8))),
    'z1': Arm('z1', 'gripperStator', (0.0, 1.5, -1.0, -0.5, 0.0, 0.0, 0.0),
              tuple(f'joint{i}' for i in range(1, 7))),
    'kinova': Arm('kinova', 'j2s6s200_end_effector', (4.80, 2.92, 1.00, 4.20, 1.44, 1.32),
                  direction=(0.0, 0.0, -1.0), joint_limits=False),
}
"""The example arms (their start postures bent, away from singularities and limits)."""


def _source(robot: str) -> str:
    """A robot name, or the absolute path of a URDF file inside example-robot-data."""
    if not robot.endswith('.urdf'):
        return robot
    try:
        from example_robot_data.robots_loader import getModelPath  # type: ignore[import-untyped]
    except ImportError as error:
        raise TaskError(f'the example arms need example-robot-data: {error}') from None
    return os.path.join(getModelPath(robot), robot)


def start_position(name: str) -> np.ndarray:
    """The tool frame's position in the base frame at the start posture of arm ``name``."""
    arm = ARMS[name]
    robot = load_robot(_source(arm.robot))
    joint, R, t = robot.frame(arm.frame)
    data = robot.model.createData()
    pinocchio().forwardKinematics(robot.model, data, robot.pinocchio_q(np.asarray(arm.q0)))
    placement = data.oMi[joint + 1]
    return np.asarray(placement.rotation @ t + placement.translation)


def arm_reach_args(name: str) -> dict[str, Any]:
    """The :func:`~.urdf.urdf_task` arguments of the reach of arm ``name``, as plain values.

    They are what a user gives ``--task urdf --task-args`` (JSON) for the same task.
    """
    if name not in ARMS:
        raise TaskError(f'unknown arm {name!r}; choose one of {", ".join(ARMS)}')
    arm = ARMS[name]
    direction = np.asarray(arm.direction, dtype=float)
    target = start_position(name) + REACH * direction / np.linalg.norm(direction)
    return dict(UR5_WEIGHTS, robot=_source(arm.robot), name=f'{name}_reach',
                frame=arm.frame, q0=list(arm.q0), target_position=[float(v) for v in target],
                planned_joints=list(arm.planned) or None, joint_limits=arm.joint_limits)


def arm_reach(name: str, **changes: Any) -> Task:
    """The reach of arm ``name`` (module docstring).

    ``changes`` override any argument of :func:`~.urdf.urdf_task` (``planned_joints=None``
    plans the gripper too).
    """
    return urdf_task(**{**arm_reach_args(name), **changes})


__all__ = ['ARMS', 'Arm', 'arm_reach', 'arm_reach_args', 'start_position']
