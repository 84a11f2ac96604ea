"""The Task: dynamics, features, weights, limits, noise, initial state and horizon.

A task is plain data plus vectorised functions (method sections 1 and 7). Every
function takes arrays with a leading batch axis: states ``(B, nx)``, inputs ``(B, nu)``.
Input limits are applied by clipping ``u`` inside :attr:`Task.dynamics` (method section 7).
A task may carry a :class:`~i2c_ros.tasks.model.CompiledModel` (every built-in does) for
the compiled E-step; without one the solver runs its kernels around the numpy functions.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from i2c_ros.tasks.model import CompiledModel
from i2c_ros.tasks.weights import CostWeights

Array = np.ndarray
Dynamics = Callable[[Array, Array], Array]
Features = Callable[[Array], Array]


@dataclass(frozen=True)
class CovarianceTarget:
    """Target terminal distribution ``N(mean, cov)`` of covariance control (method section 6)."""

    mean: Array
    cov: Array


@dataclass(frozen=True)
class Task:
    """A finite-horizon optimal control problem with a quadratic cost on features.

    Cost (method section 1)::

        J = sum_t e_t' blkdiag(Q, R) e_t + e_H' Qf e_H,
        e_t = [phi(x_t); u_t] - z_target,  e_H = phi_T(x_H) - zT_target

    ``upright_index``: the state coordinate whose upright is ``0`` (swing-up tasks);
    ``target_position_index``: where a Cartesian target sits in ``phi`` (three entries,
    the target in ``z_target``), for tasks that reach a point (the URDF tasks).
    ``locked_joints``: joints of the robot that the task does not plan, held at
    ``locked_positions`` (URDF tasks with ``planned_joints``; not in ``joint_names``).
    ``joint_kinds`` (``revolute``, ``continuous`` or ``prismatic``) and
    ``velocity_limits`` (``inf``: none) of the ``joint_names``, where known (URDF tasks):
    :mod:`i2c_ros.tasks.stiffness` reads them; ``position_limits``: ``(lower, upper)`` of
    each of the ``joint_names`` (``-inf, inf``: none), where known (URDF tasks).

    Goals (:mod:`i2c_ros.planner.goals`): ``target_orientation_index`` is where the
    frame's orientation feature sits in ``phi`` (nine entries, the target in
    ``z_target``), for URDF tasks built with one; ``target_orientation`` the active
    orientation goal as a quaternion ``(x, y, z, w)``, ``None`` while the goal has none
    (its weight then counts zero). ``goal_joints``: the joints a joint-space goal may set,
    as ``(name, index of its position in phi, index of its velocity in phi)``.
    ``cost_weights``: the named weights ``Q``, ``R`` and ``Qf`` were built from
    (:class:`~i2c_ros.tasks.weights.CostWeights`, URDF tasks). ``arm``: the robot and its
    end-effector frame (a :class:`~i2c_ros.tasks.robots.kinematics.Arm`, URDF tasks),
    for kinematics at run time. ``joint_limits``: the joint-limit features at the end of
    ``phi`` (a :class:`~i2c_ros.tasks.robots.joint_limits.JointLimits`, URDF tasks with
    ``joint_limits``). ``input_bounds``: how the solver brings ``[u_min, u_max]``
    into the inference unless told otherwise (its option ``input_bounds``,
    :data:`~i2c_ros.solver.constants.INPUT_BOUNDS`); ``clip``, the saturation inside
    :attr:`dynamics` alone, for the built-in pendulum and cart-pole (method section 7).
    """

    name: str
    nx: int
    nu: int
    dt: float
    horizon: int
    x0: Array
    x0_cov: Array
    process_noise: Array
    u_min: Array
    u_max: Array
    dynamics: Dynamics
    phi: Features
    phi_T: Features
    z_target: Array
    zT_target: Array
    Q: Array
    R: Array
    Qf: Array
    input_prior_mean: Array
    input_prior_cov: Array
    alpha0: float
    state_names: tuple[str, ...] = ()
    joint_names: tuple[str, ...] = ()
    actuated_joints: tuple[str, ...] = ()
    locked_joints: tuple[str, ...] = ()
    locked_positions: tuple[float, ...] = ()
    joint_kinds: tuple[str, ...] = ()
    velocity_limits: tuple[float, ...] = ()
    position_limits: tuple[tuple[float, float], ...] = ()
    angle_indices: tuple[int, ...] = ()
    upright_index: int | None = None
    target_position_index: int | None = None
    target_orientation_index: int | None = None
    target_orientation: tuple[float, float, float, float] | None = None
    goal_joints: tuple[tuple[str, int, int], ...] = ()
    cost_weights: CostWeights | None = None
    covariance_target: CovarianceTarget | None = None
    input_bounds: str = 'clip'
    compiled: CompiledModel | None = field(default=None, compare=False)
    arm: Any = field(default=None, compare=False, repr=False)
    joint_limits: Any = field(default=None, compare=False, repr=False)

    @property
    def nphi(self) -> int:
        """Dimension of the running state features ``phi(x)``."""
        return int(self.Q.shape[0])

    @property
    def constraint_features(self) -> int:
        """How many of the last features of ``phi`` (and ``phi_T``) are constraints.

        The joint-limit features (:mod:`~i2c_ros.tasks.robots.joint_limits`): the M-step
        does not count them as observations (method section 5).
        """
        return 0 if self.joint_limits is None else int(self.joint_limits.size)

    @property
    def nz(self) -> int:
        """Dimension of the running features ``g(x, u) = [phi(x); u]``."""
        return self.nphi + self.nu

    @property
    def nzT(self) -> int:
        """Dimension of the terminal features ``phi_T(x)``."""
        return int(self.Qf.shape[0])

    @property
    def W(self) -> Array:
        """Running weight ``blkdiag(Q, R)`` on ``g`` (method section 1)."""
        n = self.nz
        w = np.zeros((n, n))
        w[: self.nphi, : self.nphi] = self.Q
        w[self.nphi :, self.nphi :] = self.R
        return w

    def features(self, x: Array, u: Array) -> Array:
        """Running features ``g(x, u) = [phi(x); u]`` for batches ``(B, nx)``, ``(B, nu)``."""
        return np.asarray(np.concatenate([self.phi(x), u], axis=-1))

    def clip(self, u: Array) -> Array:
        """Saturate inputs to the limits."""
        return np.asarray(np.clip(u, self.u_min, self.u_max))

    def cost(self, xs: Array, us: Array) -> Array:
        """Cost ``J`` (method section 1) of ``xs (..., H+1, nx)`` and ``us (..., H, nu)``."""
        lead = xs.shape[:-2]
        H = us.shape[-2]
        x = xs[..., :H, :].reshape(-1, self.nx)
        u = us.reshape(-1, self.nu)
        e = self.features(x, u) - self.z_target
        running = np.einsum('bi,ij,bj->b', e, self.W, e).reshape(*lead, H).sum(axis=-1)
        eT = self.phi_T(xs[..., H, :].reshape(-1, self.nx)) - self.zT_target
        terminal = np.einsum('bi,ij,bj->b', eT, self.Qf, eT).reshape(lead)
        return np.asarray(running + terminal)

    def with_options(self, **changes: Any) -> Task:
        """A copy with some fields changed (for example ``horizon`` or ``process_noise``)."""
        task = replace(self, **changes)
        if 'horizon' in changes and task.input_prior_mean.shape[0] != task.horizon:
            mean = task.input_prior_mean
            reps = int(np.ceil(task.horizon / max(mean.shape[0], 1)))
            tiled = np.tile(mean, (reps, 1))[: task.horizon] if mean.size else np.zeros(
                (task.horizon, task.nu))
            task = replace(task, input_prior_mean=tiled)
        return task
