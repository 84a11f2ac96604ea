"""The shipped robot tasks, from example-robot-data's URDFs (method sections 1, 7).

- :func:`double_pendulum`: the double pendulum hanging at rest (``q = [pi, 0]``) swung
  up to the upright (``q = 0``, the tip at the top) and held there, with torque limits
  ``[0.5, 0.3]`` N m, below the static gravity torques of the links held level (0.75
  and 0.33 N m), so it has to swing. Cost on the tip's position (and velocities).
  ``dt = 0.03`` s, ``H = 100``. The URDF's joint damping is explicit in the step
  (``implicit_damping=False``, the model its published figures were measured with).
- :func:`ur5_reach`: the UR5's ``tool0`` frame from a bent pose to a Cartesian target
  0.2-0.3 m away, and held there under gravity, within the URDF's effort limits.
  ``dt = 0.02`` s, ``H = 50`` (a 1 s look-ahead for replanning).

- :func:`ur5_reach_limited`: the UR5 reach with the shoulder-lift joint's lower limit
  tightened from the URDF's ``-2 pi`` to ``UR5_SHOULDER_LIFT_LOWER = -1.45`` rad: the
  reach without limits takes it to -1.55 rad, so its plan crosses the limit; with the
  joint-limit features (:mod:`.joint_limits`) at their stiff weight
  (``STIFF_LIMIT_WEIGHT``) and ``limit_confidence = 0.95`` the arm reaches with the elbow
  and wrist instead (docs/results/limits.md).

- :func:`mjcf_arm_reach`: the tip of the shipped MJCF arm (``models/arm3.xml``, three
  hinges, motors of 4, 12 and 6 N m) from a bent pose to a point 0.2-0.3 m away, and held
  there under gravity: the robot read from MJCF (:mod:`.mjcf`), the plant MuJoCo's
  compilation of the same file. ``dt = 0.02`` s, ``H = 50``.

All take every :func:`~.urdf.urdf_task` argument (``urdf`` for a ``robot_description``
of the same robot, ``mass_scale`` and ``damping_scale`` for a mismatched plant).
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from i2c_ros.tasks.robots.joint_limits import STIFF_LIMIT_WEIGHT
from i2c_ros.tasks.robots.urdf import urdf_task
from i2c_ros.tasks.task import Task

DOUBLE_PENDULUM_TIP = (0.0, 0.0, 0.2)  # link2's far end, in its frame (the COM is at 0.1)
DOUBLE_PENDULUM_UP = (0.0290872, 0.0, 0.335)  # that point upright (q = 0), base frame
UR5_Q0 = (0.0, -1.2, 1.6, -1.9, -1.5708, 0.0)
UR5_TARGET = (0.45, 0.25, 0.45)
UR5_WEIGHTS: dict[str, Any] = dict(
    dt=0.02, horizon=50, position_weight=1e4, joint_weight=1.0, velocity_weight=1.0,
    torque_weight=1.0, terminal_scale=10.0, process_noise=1e-6, x0_cov=1e-6,
    input_prior_std=0.2, alpha0=0.1)
"""The UR5 reach's step, horizon, weights, noises and prior (reused by :mod:`.arms`)."""
UR5_SHOULDER_LIFT_LOWER = -1.45
"""The tightened lower limit (rad) of the UR5's shoulder-lift joint in the limited reach."""
UR5_LIMIT_CONFIDENCE = 0.95
"""The limited reach's ``limit_confidence``."""
ARM3_MJCF = Path(__file__).resolve().parent / 'models' / 'arm3.xml'
"""The shipped MJCF arm of :func:`mjcf_arm_reach`."""
ARM3_Q0 = (0.0, 0.4, 1.2)
ARM3_TARGET = (0.25, 0.2, 0.25)


def double_pendulum(**changes: Any) -> Task:
    """Double-pendulum swing-up (module docstring); ``changes`` override the defaults."""
    args: dict[str, Any] = dict(
        robot='double_pendulum', name='double_pendulum', frame='link2',
        frame_offset=DOUBLE_PENDULUM_TIP, q0=(np.pi, 0.0), target_q=(0.0, 0.0),
        target_position=DOUBLE_PENDULUM_UP, u_max=(0.5, 0.3), v_max=30.0, dt=0.03, horizon=100,
        position_weight=1e3, joint_weight=0.0, velocity_weight=0.1, torque_weight=1.0,
        terminal_scale=10.0, process_noise=1e-5, x0_cov=1e-5, input_prior_std=0.5,
        alpha0=0.1, upright_index=0, implicit_damping=False)
    args.update(changes)
    return urdf_task(**args)


def ur5_reach(**changes: Any) -> Task:
    """UR5 reach and hold (module docstring); ``changes`` override the defaults."""
    args: dict[str, Any] = dict(UR5_WEIGHTS, robot='ur5', name='ur5_reach', frame='tool0',
                                q0=UR5_Q0, target_position=UR5_TARGET)
    args.update(changes)
    return urdf_task(**args)


def ur5_reach_limited(**changes: Any) -> Task:
    """UR5 reach with the shoulder-lift limit tightened (module docstring)."""
    args: dict[str, Any] = dict(
        name='ur5_reach_limited', joint_limits=True, limit_confidence=UR5_LIMIT_CONFIDENCE,
        limit_weight=STIFF_LIMIT_WEIGHT,
        position_limits={'shoulder_lift_joint': (UR5_SHOULDER_LIFT_LOWER, 2.0 * np.pi)})
    args.update(changes)
    return ur5_reach(**args)


def mjcf_arm_reach(**changes: Any) -> Task:
    """The MJCF arm's reach and hold (module docstring); ``changes`` override the defaults."""
    args: dict[str, Any] = dict(UR5_WEIGHTS, mjcf=str(ARM3_MJCF), name='mjcf_arm_reach',
                                frame='tip', q0=ARM3_Q0, target_position=ARM3_TARGET)
    args.update(changes)
    return urdf_task(**args)
