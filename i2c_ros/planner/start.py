"""What to send before the first plan exists: hold the current position, or gravity alone.

ROS-free; the planner node's ``start_output`` calls these with the first received state
``x`` while :meth:`RecedingHorizon.first_plan` solves from it::

    hold_output(task, x) -> Policy     # u = clip(k + K x'), for every state x' until then
    gravity_output(task, x) -> array   # the static gravity torque at x's position, clipped

:func:`hold_output` is the infinite-horizon LQR about the held state ``x* = [q; 0]`` (the
positions of ``x``, zero velocities) and its equilibrium input ``u*`` (the gravity torque
for a URDF task), on the task's own step linearised there. An LQR rather than a PD law
with hand-set gains: its gains come from the model (the inertia's coupling, the step
``dt``, the input limits), so the closed loop of the linearised step is stable by
construction for any robot the task describes, where a fixed PD law must be tuned per
robot and goes unstable on light distal links at a coarse ``dt``. Its weights follow
Bryson's rule: ``Q = diag(1 / position_tolerance^2, 1 / velocity_tolerance^2)``,
``R = diag(1 / u_max^2)`` (the deviations one accepts against the full torque). It is a
one-step :class:`~i2c_ros.solver.policy.Policy` (``u = k + K x``, not gated), so the node
runs it through the same path as a plan's policy (``policy.act(0, x)``). Far from ``x*``
the clipped inputs make it a saturated hold, not a plan.
"""
from __future__ import annotations

import numpy as np
from scipy.linalg import solve_discrete_are

from i2c_ros.baselines.derivatives import dynamics_jacobians
from i2c_ros.baselines.lqr import feedback_policy
from i2c_ros.solver.policy import Policy
from i2c_ros.tasks.robots.kinematics import Arm
from i2c_ros.tasks.task import Task

Array = np.ndarray
POSITION_TOLERANCE = 0.01
VELOCITY_TOLERANCE = 0.1


class StartError(ValueError):
    """A start output the task cannot give (one line saying why)."""


def _state(task: Task, x: Array) -> Array:
    out = np.asarray(x, dtype=float)
    if out.shape != (task.nx,) or not np.all(np.isfinite(out)):
        raise StartError(f'the state must be {task.nx} finite numbers, got shape {out.shape}')
    return out


def gravity_output(task: Task, x: Array) -> Array:
    """The static gravity torque ``(nu,)`` of the actuated joints at ``x``'s position, clipped.

    Pinocchio's generalised gravity (``rnea`` at zero velocity and acceleration) of the
    task's nominal robot; a task without a robot model is one :class:`StartError` line.
    """
    x = _state(task, x)
    arm = task.arm
    if not isinstance(arm, Arm):
        raise StartError(f'task {task.name!r} has no robot model for a gravity output '
                         '(URDF tasks only)')
    n = arm.robot.nj
    return np.asarray(task.clip(arm.gravity(x[:n])[list(arm.actuated)][None])[0])


def _equilibrium(task: Task, held: Array) -> Array:
    """The input holding ``held``: the gravity torque, else least squares on the step."""
    if isinstance(task.arm, Arm):
        return gravity_output(task, held)
    zero = np.zeros(task.nu)
    _, B = dynamics_jacobians(task, held[None], zero[None])
    rest = held - task.dynamics(held[None], zero[None])[0]
    return np.asarray(task.clip(np.linalg.lstsq(B[0], rest, rcond=None)[0][None])[0])


def hold_output(task: Task, x: Array, position_tolerance: float = POSITION_TOLERANCE,
                velocity_tolerance: float = VELOCITY_TOLERANCE) -> Policy:
    """The LQR hold of ``x``'s position at zero velocity (module docstring).

    The state must be positions then velocities of the task's joints (``nx = 2 n``);
    otherwise, or for tolerances that are not positive, one :class:`StartError` line.
    """
    x = _state(task, x)
    n = len(task.joint_names)
    if task.nx != 2 * n:
        raise StartError(f'task {task.name!r}: a hold needs the state as positions then '
                         f'velocities of its {n} joints, got nx = {task.nx}')
    if not (position_tolerance > 0.0 and velocity_tolerance > 0.0):
        raise StartError('the hold tolerances must be positive')
    held = np.concatenate([x[:n], np.zeros(n)])
    u = _equilibrium(task, held)
    A, B = dynamics_jacobians(task, held[None], u[None])
    Q = np.diag(np.concatenate([np.full(n, position_tolerance ** -2.0),
                                np.full(n, velocity_tolerance ** -2.0)]))
    scale = np.where(np.isfinite(task.u_max), np.abs(task.u_max), 1.0)
    R = np.diag(1.0 / scale ** 2)
    P = solve_discrete_are(A[0], B[0], Q, R)
    gain = -np.linalg.solve(R + B[0].T @ P @ B[0], B[0].T @ P @ A[0])
    return feedback_policy(task, held[None], u[None], gain[None])


__all__ = ['POSITION_TOLERANCE', 'StartError', 'VELOCITY_TOLERANCE', 'gravity_output',
           'hold_output']
