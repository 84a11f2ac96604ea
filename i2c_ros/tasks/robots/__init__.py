"""Robots from URDF (or MJCF) through Pinocchio (method sections 1, 3 and 7).

:func:`urdf_task` plans for any fixed-base robot Pinocchio reads: a URDF file, the URDF
text of ``robot_description`` or an example-robot-data name (:mod:`.description`). The
step and features are Pinocchio's articulated-body algorithm and forward kinematics as
CasADi expressions (:mod:`.symbolic`), run as generated C code from the compiled E-step
(:mod:`.native`), or through Pinocchio's Python API (:mod:`.pinocchio_path`). The
shipped tasks are :func:`double_pendulum`, :func:`ur5_reach` and
:func:`ur5_reach_limited`, and :func:`mjcf_arm_reach`, a robot read from an MJCF file
(:mod:`.mjcf`) (:mod:`.shipped`).
"""
from i2c_ros.tasks.robots.description import Robot, load_robot
from i2c_ros.tasks.robots.shipped import (
    double_pendulum,
    mjcf_arm_reach,
    ur5_reach,
    ur5_reach_limited,
)
from i2c_ros.tasks.robots.urdf import urdf_task

__all__ = ['Robot', 'double_pendulum', 'load_robot', 'mjcf_arm_reach', 'ur5_reach',
           'ur5_reach_limited', 'urdf_task']
