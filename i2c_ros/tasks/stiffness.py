"""How fast each joint of a task can move in one step: the one line for a stiff robot.

A light distal link (a finger, a gripper, a small wrist) driven at its effort limit
accelerates orders of magnitude faster than the arm's other joints when the URDF leaves
out the drive's rotor inertia; one step of the input prior can then move its velocity by
many times its limit, the step's velocity bound saturates, the dynamics lose rank and the
E-step's covariances become singular (method section 2, steps 2-3).
:func:`joint_speeds` measures, for each actuated joint, the acceleration its own input
gives at the effort limit (from the task's dynamics about ``x0`` and the first input-prior
mean: the diagonal of ``(M + diag(armature))^-1`` times ``u_max``) and what one step of
``dt`` does with it against the joint's velocity limit; :func:`stiffness_line` is the
sentence naming the fastest one and what to do; :func:`check_step` raises it as a
:class:`~i2c_ros.tasks.validation.TaskError` above a given ratio. The solver adds the line
to its error when an E-step fails.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from i2c_ros.tasks.task import Task
from i2c_ros.tasks.validation import TaskError

HINT_RATIO = 20.0
"""A joint whose one step at the effort limit exceeds its velocity limit this many times
is named when an E-step fails."""


@dataclass(frozen=True)
class JointSpeed:
    """One actuated joint: its acceleration at the effort limit and one step of it."""

    joint: str
    prismatic: bool
    effort: float          # the input's limit (N m or N)
    acceleration: float    # rad/s^2 or m/s^2 at that effort, from rest at x0
    step_velocity: float   # dt * acceleration
    velocity_limit: float  # inf: none

    @property
    def ratio(self) -> float:
        """``step_velocity / velocity_limit`` (0 without a limit)."""
        return self.step_velocity / self.velocity_limit if np.isfinite(self.velocity_limit) \
            else 0.0


def joint_speeds(task: Task, h: float = 1e-6) -> list[JointSpeed]:
    """Every actuated joint's :class:`JointSpeed` (module docstring).

    For tasks whose state is ``[q; v]`` over ``joint_names``; empty for other tasks.
    """
    n = len(task.joint_names)
    if n == 0 or task.nx != 2 * n or len(task.actuated_joints) != task.nu \
            or not all(a in task.joint_names for a in task.actuated_joints):
        return []
    x = np.asarray(task.x0, dtype=float)
    u = np.clip(np.asarray(task.input_prior_mean, dtype=float)[0], task.u_min, task.u_max)
    hi = np.asarray(task.u_max, dtype=float)
    out = []
    for k, name in enumerate(task.actuated_joints):
        j = task.joint_names.index(name)
        step = h * max(1.0, abs(float(hi[k])) if np.isfinite(hi[k]) else 1.0)
        up, down = u.copy(), u.copy()
        up[k] += step
        down[k] -= step
        y = task.dynamics(np.stack([x, x]), np.stack([up, down]))
        dv_du = float(y[0, n + j] - y[1, n + j]) / (2 * step)  # dt (M + a)^-1_jj
        acceleration = abs(dv_du) / task.dt * float(hi[k])
        limit = float(task.velocity_limits[j]) if task.velocity_limits else np.inf
        kind = task.joint_kinds[j] if task.joint_kinds else ''
        out.append(JointSpeed(name, kind == 'prismatic', float(hi[k]), acceleration,
                              task.dt * acceleration, limit))
    return out


def fastest_joint(task: Task) -> JointSpeed | None:
    """The joint with the largest step-to-limit ratio, or None.

    Without velocity limits, the one with the largest acceleration; None for a task
    :func:`joint_speeds` cannot read.
    """
    speeds = joint_speeds(task)
    if not speeds:
        return None
    return max(speeds, key=lambda s: (s.ratio, s.acceleration))


def stiffness_line(speed: JointSpeed, dt: float) -> str:
    """One sentence: the joint, its acceleration at the effort limit, and what to do."""
    unit, force = ('m', 'N') if speed.prismatic else ('rad', 'N m')
    text = (f'joint {speed.joint} accelerates {speed.acceleration:.2g} {unit}/s^2 at its '
            f'effort limit ({speed.effort:g} {force})')
    if np.isfinite(speed.velocity_limit):
        text += (f': one step of {dt:g} s moves its velocity {speed.ratio:.3g} times its limit '
                 f'of {speed.velocity_limit:g} {unit}/s')
    return text + ('; lock it (planned_joints / locked_joints), give it armature (rotor '
                   'inertia), or lower dt')


def check_step(task: Task, max_ratio: float) -> None:
    """Raise :class:`TaskError` (:func:`stiffness_line`) for a joint too fast for ``dt``.

    When a joint's one step at the effort limit exceeds ``max_ratio`` times its velocity
    limit.
    """
    speed = fastest_joint(task)
    if speed is not None and speed.ratio > max_ratio:
        raise TaskError(f'{task.name}: {stiffness_line(speed, task.dt)}')


def failure_hint(task: Task) -> str:
    """The :func:`stiffness_line` of the fastest joint, for the solver's error message.

    Only when its ratio exceeds :data:`HINT_RATIO`; else ``''``.
    """
    try:
        speed = fastest_joint(task)
    except Exception:  # noqa: BLE001 - a hint must never hide the error it explains
        return ''
    if speed is None or speed.ratio <= HINT_RATIO:
        return ''
    return stiffness_line(speed, task.dt)


__all__ = ['HINT_RATIO', 'JointSpeed', 'check_step', 'failure_hint', 'fastest_joint',
           'joint_speeds', 'stiffness_line']
