"""Tasks from URDF: any fixed-base robot Pinocchio reads, planned by i2c (method sections 1, 7).

:func:`urdf_task` builds a :class:`~i2c_ros.tasks.Task` from a URDF file, the URDF text
(``robot_description``) or an example-robot-data name. State ``x = [q; v]`` over the
URDF's joints in Pinocchio's order (:attr:`Task.joint_names`, the order the nodes map
``JointState`` in); inputs are the torques (forces) of the actuated joints, limited to
the URDF's effort limits or the given ones; the step is semi-implicit Euler on the
articulated-body forward dynamics with the URDF's damping and friction (:mod:`.symbolic`).
The same task from an MJCF file (``mjcf``, :mod:`.mjcf`): its motors are the actuated
joints and give the effort limits.

Cost (method section 1) on the features ``phi = [q; v; p; r]`` (``p`` the end-effector
point, when a ``frame`` is given; ``r`` its orientation feature, when an orientation is
asked) and the torques::

    J = sum_t  w_q |q - q*|^2 + w_v |v|^2 + w_p |p - p*|^2 + w_o |r - r*|^2
               + sum_i w_u (u_i - u*_i)^2 / u_max_i^2
        + terminal: the same state terms times ``terminal_scale``

built by :func:`~i2c_ros.tasks.weights.weight_matrices` from the six named weights
(:attr:`Task.cost_weights`). ``p*`` is ``target_position``; ``q*`` is ``target_q``, else
the inverse kinematics of ``p*`` (and of the orientation, when given) from ``q0`` (a
posture the reach settles in); ``u*`` is the static gravity torque at ``q*`` (so holding
a pose under gravity costs nothing), clipped to the limits.

Orientation: ``r = vec(R) / sqrt(2)`` of the frame's rotation ``R``
(:func:`~.symbolic.orientation_feature`: smooth, exact Jacobian, finite at the target;
``w_o |r - r*|^2 = w_o theta^2`` near the goal, ``theta`` the angle to it). The feature is
in ``phi`` when ``target_orientation`` (a quaternion ``x, y, z, w``) or
``orientation_weight`` is given, so a task without them has the features (and the
generated code) of before; :attr:`Task.target_orientation_index` says where it sits.
``orientation_weight`` counts while the task has an orientation goal
(:attr:`Task.target_orientation`), and defaults to ``ORIENTATION_PER_POSITION``
times ``position_weight`` with a ``target_orientation``, to 0 without. Give
``orientation_weight`` alone to have the feature for orientation goals at run time
(:mod:`i2c_ros.planner.goals`); its target is then the frame's rotation at ``q*``.

Joints to plan: ``planned_joints`` (the others locked) or ``locked_joints`` (a list, or a
mapping to their positions); a locked joint is held at its given position, else at its
entry of ``q0`` when ``q0`` covers every URDF joint, else at 0 (within its limits). The
state then covers the planned joints only (:attr:`Task.joint_names`), the locked joints
and positions are recorded on the task (:attr:`Task.locked_joints`,
:attr:`Task.locked_positions`) for the nodes to hold. ``armature`` (the rotor inertia
reflected through the gearbox) adds to each joint's inertia, from the URDF where it gives
one (:func:`~.description.urdf_armature`), else as given; it is the usual remedy for light
distal links whose URDF leaves the drive out. ``implicit_damping`` makes the URDF's
damping and friction linearly implicit in the step (:mod:`.symbolic`). The Coulomb
friction is smoothed as ``friction tanh(v / friction_eps)``: near rest a damper of slope
``friction / friction_eps``, beyond ``friction_eps`` a constant torque. A linearisation
about a joint at rest takes that slope for the whole step, so the width (default 0.1
rad/s or m/s) should be about the velocity change of a step rather than much smaller.

The model runs as C code generated from it (:mod:`.native`, the compiled E-step) or,
with ``compiled=False``, through Pinocchio's Python API (:mod:`.pinocchio_path`).
"""
from __future__ import annotations

import copy
from collections.abc import Mapping, Sequence
from dataclasses import replace

import numpy as np

from i2c_ros.tasks.model import CompiledModel, batch_dynamics, batch_features
from i2c_ros.tasks.robots import joint_limits as jl
from i2c_ros.tasks.robots.description import Robot, load_robot
from i2c_ros.tasks.robots.kinematics import (
    QUATERNION_TOLERANCE,
    Arm,
    inverse_kinematics,
    quaternion_matrix,
)
from i2c_ros.tasks.robots.mjcf import load_mjcf
from i2c_ros.tasks.robots.native import build_library, c_source, contract_functions
from i2c_ros.tasks.robots.pinocchio_path import PinocchioModel
from i2c_ros.tasks.robots.symbolic import INERTIA_PARAMS, Layout, armed_joints, expressions
from i2c_ros.tasks.task import Task
from i2c_ros.tasks.validation import TaskError
from i2c_ros.tasks.weights import CostWeights, WeightError, weight_matrices

Array = np.ndarray
Vector = float | Sequence[float] | None
Joints = Sequence[str] | Mapping[str, float] | None
_LIBRARIES: dict[tuple[str, bool], tuple[object, ...]] = {}
ORIENTATION_PER_POSITION = 0.1
"""The default ``orientation_weight`` per ``position_weight`` (m^2 per rad^2): an
orientation error of 0.016 rad costs as much as a position error of 5 mm. Weaker (0.01),
the UR5 held some orientation goals 0.06-0.14 rad off, where the M-step had lowered
alpha (docs/results/goals.md)."""


def _vector(name: str, value: Vector, n: int, default: Array, infinite: bool = False
            ) -> Array:
    if value is None:
        return np.asarray(default, dtype=float)
    out = np.asarray(value, dtype=float)
    if out.ndim == 0:
        out = np.full(n, float(out))
    ok = (out > 0.0) if infinite else np.isfinite(out)
    if out.shape != (n,) or not np.all(ok):
        kind = 'positive' if infinite else 'finite'
        raise TaskError(f'{name} must be a number or {n} {kind} numbers, got {value!r}')
    return out


def _names(kind: str, value: object) -> list[str]:
    if isinstance(value, str) or not isinstance(value, (Sequence, Mapping)) \
            or not all(isinstance(v, str) for v in value):
        raise TaskError(f'{kind} must be a list of joint names, got {value!r}')
    return list(value)


def _lock(robot: Robot, planned: Sequence[str] | None, locked: Joints,
          q0: Vector) -> tuple[Robot, Vector]:
    """The robot with the joints not planned held (module docstring), and ``q0`` of the rest."""
    if planned is None and not locked:
        return robot, q0
    names = list(robot.joint_names)
    given = dict(locked) if isinstance(locked, Mapping) else {}
    chosen = _names('locked_joints', locked) if locked else []
    if planned is not None:
        keep = _names('planned_joints', planned)
        unknown = [j for j in keep if j not in names]
        if unknown or not keep:
            raise TaskError(f'{robot.source}: planned_joints {keep!r} must name joints of '
                            f'{names}')
        both = [j for j in chosen if j in keep]
        if both:
            raise TaskError(f'{robot.source}: joints {both} are both planned and locked')
        chosen = [j for j in names if j not in keep]
    unknown = [j for j in chosen if j not in names]
    if unknown:
        raise TaskError(f'{robot.source}: locked_joints {unknown!r} are not joints of {names}')
    full = None
    if q0 is not None and np.ndim(q0) == 1 and len(q0) == len(names):  # type: ignore[arg-type]
        full = _vector('q0', q0, len(names), np.zeros(len(names)))
    positions = {}
    for j in chosen:
        i = names.index(j)
        if j in given:
            positions[j] = given[j]
        elif full is not None:
            positions[j] = float(full[i])
        else:
            positions[j] = float(np.clip(0.0, robot.lower[i], robot.upper[i]))
    reduced = robot.lock(positions)
    if full is not None:
        q0 = [float(full[names.index(j)]) for j in reduced.joint_names]
    return reduced, q0


def _armature(robot: Robot, armature: Vector | Mapping[str, float]) -> Array:
    """Per joint: ``armature`` as given (a number, one per joint, or by name), else the URDF's."""
    if isinstance(armature, Mapping):
        unknown = [j for j in armature if j not in robot.joint_names]
        if unknown:
            raise TaskError(f'{robot.source}: armature names {unknown!r}, not planned joints '
                            f'of {list(robot.joint_names)}')
        out = robot.armature.copy()
        for name, value in armature.items():
            out[robot.joint_names.index(name)] = float(value)
    else:
        out = _vector('armature', armature, robot.nj, robot.armature)
    if not np.all(np.isfinite(out)) or np.any(out < 0.0):
        raise TaskError(f'armature must be finite and >= 0, got {armature!r}')
    return out


def _load(robot: str, urdf: str, mjcf: str) -> Robot:
    """The robot of ``robot`` or ``urdf`` (:func:`~.description.load_robot`), or of ``mjcf``."""
    if not mjcf:
        return load_robot(urdf or robot)
    if robot or urdf:
        raise TaskError('give the robot once: mjcf, or robot/urdf, not both')
    return load_mjcf(mjcf)


def _motor_joints(robot: Robot, actuated: Sequence[str] | None) -> list[int]:
    """An MJCF robot's actuated joints: its motors' (:mod:`.mjcf`); each planned joint has one."""
    if actuated is not None:
        raise TaskError(f'{robot.source}: the MJCF motors give the actuated joints; drop '
                        'actuated (lock a joint to leave it out)')
    bare = [name for name in robot.joint_names if name not in robot.motors]
    if bare:
        raise TaskError(f'{robot.source}: joints {bare} have no <motor>: add one, or lock them '
                        '(locked_joints)')
    return list(range(robot.nj))


def _actuated(robot: Robot, actuated: Sequence[str] | None) -> list[int]:
    if robot.mjcf:
        return _motor_joints(robot, actuated)
    if actuated is None:
        return list(range(robot.nj))
    unknown = [a for a in actuated if a not in robot.joint_names]
    if unknown or not actuated:
        raise TaskError(f'{robot.source}: actuated joints {list(actuated)!r} must name '
                        f'joints of {list(robot.joint_names)}')
    return [robot.joint_names.index(a) for a in actuated]


def _limits(robot: Robot, joints: list[int], u_max: Vector) -> Array:
    limits = _vector('u_max', u_max, len(joints), robot.effort[joints])
    missing = [robot.joint_names[j] for j, m in zip(joints, limits) if not m > 0.0]
    if missing:
        raise TaskError(f'{robot.source}: joints {missing} have no effort limit in the '
                        f'{"MJCF" if robot.mjcf else "URDF"}; give u_max')
    return limits


def _quaternion(value: Sequence[float]) -> Array:
    """A unit quaternion ``(x, y, z, w)`` (norm within ``QUATERNION_TOLERANCE`` of 1)."""
    out = np.asarray(value, dtype=float)
    if out.shape != (4,) or not np.all(np.isfinite(out)) \
            or abs(float(np.linalg.norm(out)) - 1.0) > QUATERNION_TOLERANCE:
        raise TaskError(f'target_orientation must be a unit quaternion (x, y, z, w), '
                        f'got {value!r}')
    return np.asarray(out / np.linalg.norm(out))


def _arm(robot: Robot, joints: list[int], frame: str, frame_offset: Sequence[float],
         orientation: bool) -> Arm:
    """The task's :class:`~.kinematics.Arm`: the robot, its actuated joints and the frame."""
    if not frame:
        return Arm(robot, tuple(joints))
    joint, R, t = robot.frame(frame)
    if joint < 0:
        raise TaskError(f'{robot.source}: frame {frame!r} is fixed to the base')
    n = robot.nj
    return Arm(robot, tuple(joints), frame, joint, t + R @ np.asarray(frame_offset, dtype=float),
               R, 2 * n, 2 * n + 3 if orientation else None)


def compiled_model(robot: Robot, actuated: list[int], point: tuple[int, Array] | None,
                   params: Array, tangent: bool = True, rotation: Array | None = None,
                   limits: bool = False) -> CompiledModel:
    """The robot's :class:`CompiledModel` (:mod:`.native`), its library loaded once.

    The code has the armature term on the joints that carry one at ``params``
    (:func:`~.symbolic.armed_joints`); parameters that give another joint one need
    their own model. ``rotation``: the frame's rotation in the point's joint, for the
    orientation feature (:func:`~.symbolic.orientation_feature`; ``None``: none);
    ``limits``: the joint-limit features (:func:`~.symbolic.limit_features`).
    """
    armed = armed_joints(Layout(robot.nj, len(actuated)), params)
    source = c_source(expressions(robot, actuated, point, armed, rotation, limits))
    key = (source, tangent)
    if key not in _LIBRARIES:
        _LIBRARIES[key] = contract_functions(build_library(source), tangent)
    dynamics, features, dynamics_jacobian, features_jacobian, _ = _LIBRARIES[key]
    if not tangent:
        return CompiledModel(dynamics, features, features, params)
    return CompiledModel(dynamics, features, features, params, dynamics_jacobian,
                         features_jacobian)


def _goal(arm: Arm, q_start: Array, target_position: Sequence[float] | None,
          target_q: Sequence[float] | None, target_orientation: Sequence[float] | None
          ) -> tuple[Array, Array, Array | None]:
    """``(q*, p*, R*)``: the posture, point and rotation targets (module docstring).

    ``R*`` is the ``target_orientation``, else the frame's rotation at ``q*`` (``None``
    without an orientation feature).
    """
    n = arm.robot.nj
    if target_position is not None and arm.joint < 0:
        raise TaskError('target_position needs the end-effector frame (frame=...)')
    p_goal = np.zeros(3) if target_position is None else \
        _vector('target_position', target_position, 3, np.zeros(3))
    R_goal = None if target_orientation is None else \
        quaternion_matrix(_quaternion(target_orientation))
    if target_q is not None:
        q_goal = _vector('target_q', target_q, n, np.zeros(n))
    elif target_position is not None:
        q_goal = inverse_kinematics(arm, q_start, p_goal, R_goal)
    else:
        q_goal = q_start
    if arm.orientation_index is not None and R_goal is None:
        R_goal = arm.pose(q_goal)[1]
    return q_goal, p_goal, R_goal


def _weights(position_weight: float, orientation_weight: float | None, joint_weight: float,
             velocity_weight: float, torque_weight: float, terminal_scale: float,
             target_orientation: Sequence[float] | None, limit_weight: float) -> CostWeights:
    """The task's :class:`~i2c_ros.tasks.weights.CostWeights`; one :class:`TaskError` line."""
    if orientation_weight is None:
        orientation_weight = 0.0 if target_orientation is None else \
            ORIENTATION_PER_POSITION * float(position_weight)
    try:
        return CostWeights(position_weight, orientation_weight, joint_weight,
                           velocity_weight, torque_weight, terminal_scale, limit_weight)
    except WeightError as error:
        raise TaskError(str(error)) from None


def _limited(robot: Robot, q_start: Array, position_limits: Mapping[str, Sequence[float]] | None,
             joint_limits: bool, margin: float, confidence: float | None, weight: float
             ) -> Robot:
    """The robot with the ``position_limits`` given; bad limit inputs one :class:`TaskError`."""
    lower, upper = jl.overridden(robot.joint_names, robot.lower, robot.upper, position_limits)
    if joint_limits:
        jl.check_options(float(margin), confidence, float(weight))
        jl.check_start(robot.joint_names, q_start, lower, upper, float(margin))
    return replace(robot, lower=lower, upper=upper)


def _rebuild(model: CompiledModel | None, plain: PinocchioModel | None, params: Array,
             layout: Layout, nphi: int) -> jl.Rebuild:
    """The task's model at new limit bounds (:func:`~.joint_limits.tightened`)."""
    nx = 2 * layout.nj

    def at(bounds: Array) -> tuple[CompiledModel | None, object, object]:
        p = params.copy()
        p[layout.limit_lower], p[layout.limit_upper], p[layout.limit_speed] = bounds
        if model is not None:
            new = replace(model, params=p)
            return new, batch_dynamics(new, nx), batch_features(new, nphi)
        assert plain is not None
        other = copy.copy(plain)
        other.p = p
        return None, other.dynamics, other.phi

    return at


def urdf_task(robot: str = '', urdf: str = '', mjcf: str = '', *, name: str = '',
              frame: str = '',
              frame_offset: Sequence[float] = (0.0, 0.0, 0.0),
              target_position: Sequence[float] | None = None,
              target_orientation: Sequence[float] | None = None,
              target_q: Sequence[float] | None = None, q0: Sequence[float] | None = None,
              actuated: Sequence[str] | None = None, planned_joints: Sequence[str] | None = None,
              locked_joints: Joints = None, armature: Vector | Mapping[str, float] = None,
              implicit_damping: bool = True, u_max: Vector = None,
              v_max: Vector = None,
              damping: Vector = None, friction: Vector = None, friction_eps: float = 0.1,
              mass_scale: float = 1.0, damping_scale: float = 1.0, dt: float = 0.01,
              horizon: int = 100, position_weight: float = 0.0,
              orientation_weight: float | None = None, joint_weight: float = 0.0,
              velocity_weight: float = 1.0, torque_weight: float = 1.0,
              terminal_scale: float = 10.0, process_noise: float = 1e-6,
              x0_cov: float = 1e-6, input_prior_std: float = 0.5, alpha0: float = 1.0,
              compiled: bool = True, tangent: bool = True, upright_index: int | None = None,
              joint_limits: bool = False, limit_margin: float = 0.0,
              limit_confidence: float | None = None, limit_weight: float = jl.LIMIT_WEIGHT,
              position_limits: Mapping[str, Sequence[float]] | None = None,
              seed: int = 0) -> Task:
    """A task for the robot ``robot`` (file, URDF text or name), ``urdf`` (text) or ``mjcf``.

    ``mjcf``: an MJCF file (:mod:`.mjcf`), whose motors give the actuated joints and their
    effort limits; one of ``mjcf`` and ``robot``/``urdf``.
    See the module docstring for the cost. ``mass_scale`` and ``damping_scale`` scale
    every body's inertial parameters and the joint damping (model mismatch for a
    simulator: the planner keeps the nominal robot); ``input_prior_std`` is the input
    prior's standard deviation as a fraction of ``u_max``, its mean the gravity torque
    at ``q0``; ``v_max`` bounds the step's velocities (default: the URDF's velocity
    limits where it has them); ``tangent`` answers linearisation stencils from the exact Jacobian
    and gives the compiled model's Jacobians. ``planned_joints``, ``locked_joints``,
    ``armature`` and ``implicit_damping``: the module docstring; ``q0``, ``target_q``,
    ``damping``, ``friction``, ``v_max`` and a list of ``armature`` values cover the
    planned joints (``q0`` may also cover every URDF joint). ``target_orientation`` and
    ``orientation_weight``: the orientation feature (module docstring).
    ``joint_limits``, ``limit_margin``, ``limit_confidence`` and ``limit_weight``: the
    joint-limit features (:mod:`.joint_limits`); ``position_limits``: ``(lower, upper)``
    by joint name in place of the URDF's.
    """
    description, start = _lock(_load(robot, urdf, mjcf), planned_joints, locked_joints, q0)
    n = description.nj
    joints = _actuated(description, actuated)
    nu = len(joints)
    hi = _limits(description, joints, u_max)
    q_start = _vector('q0', start, n, np.zeros(n))
    description = _limited(description, q_start, position_limits, joint_limits, limit_margin,
                           limit_confidence, limit_weight)
    oriented = target_orientation is not None or orientation_weight is not None
    if oriented and not frame:
        raise TaskError('target_orientation and orientation_weight need the end-effector '
                        'frame (frame=...)')
    arm = _arm(description, joints, frame, frame_offset, oriented)
    weights = _weights(position_weight, orientation_weight, joint_weight, velocity_weight,
                       torque_weight, terminal_scale, target_orientation,
                       float(limit_weight) if joint_limits else 0.0)
    q_goal, p_goal, R_goal = _goal(arm, q_start, target_position, target_q,
                                   target_orientation)
    inertia = description.inertia * float(mass_scale)
    v_limits = _vector('v_max', v_max, n, description.velocity, infinite=True)
    limits = jl.JointLimits(description.lower, description.upper, v_limits,
                            float(limit_margin), limit_confidence, 0, np.zeros(n), np.zeros(n))
    params = Layout(n, nu).pack(
        dt, description.gravity, friction_eps, -hi, hi,
        _vector('damping', damping, n, description.damping) * float(damping_scale),
        _vector('friction', friction, n, description.friction), inertia,
        _vector('v_max', v_max, n, description.velocity, infinite=True),
        _armature(description, armature), bool(implicit_damping), limits.bounds())
    point = None if arm.joint < 0 else (arm.joint, arm.offset)
    rotation = arm.rotation if oriented else None
    if compiled:
        model: CompiledModel | None = compiled_model(description, joints, point, params,
                                                     tangent, rotation, joint_limits)
        assert model is not None
        nphi = 2 * n * (2 if joint_limits else 1) + (3 if point is not None else 0) \
            + (9 if oriented else 0)
        f, phi = batch_dynamics(model, 2 * n), batch_features(model, nphi)
        plain = None
    else:
        plain = PinocchioModel(description, joints, point, params, tangent, rotation,
                               joint_limits)
        model, f, phi, nphi = None, plain.dynamics, plain.phi, plain.nphi
    limits = replace(limits, index=nphi - 2 * n, rebuild=_rebuild(model, plain, params,
                                                                   Layout(n, nu), nphi))
    u_goal = np.clip(arm.gravity(q_goal)[joints], -hi, hi)
    u_prior = np.clip(arm.gravity(q_start)[joints], -hi, hi)
    Q, R, Qf = weight_matrices(weights, n, hi, 3 if point is not None else 0,
                               9 if oriented else 0, target_orientation is not None)
    state_target = np.concatenate([q_goal, np.zeros(n), p_goal[: 3 if point is not None else 0]]
                                  + ([] if R_goal is None else
                                     [R_goal.ravel(order='F') / np.sqrt(2.0)])
                                  + ([np.zeros(2 * n)] if joint_limits else []))
    rng = np.random.default_rng(seed)
    return Task(
        name=name or f'{"mjcf" if mjcf else "urdf"}:{description.source}', nx=2 * n, nu=nu,
        dt=dt, horizon=horizon,
        x0=np.concatenate([q_start, np.zeros(n)]), x0_cov=x0_cov * np.eye(2 * n),
        process_noise=process_noise * np.eye(2 * n), u_min=-hi, u_max=hi,
        dynamics=f, phi=phi, phi_T=phi,
        z_target=np.concatenate([state_target, u_goal]), zT_target=state_target,
        Q=Q, R=R, Qf=Qf,
        input_prior_mean=u_prior + 1e-3 * hi * rng.standard_normal((horizon, nu)),
        input_prior_cov=np.diag((input_prior_std * hi) ** 2), alpha0=alpha0,
        state_names=tuple(f'{j}_position' for j in description.joint_names)
        + tuple(f'{j}_velocity' for j in description.joint_names),
        joint_names=description.joint_names,
        actuated_joints=tuple(description.joint_names[j] for j in joints),
        joint_kinds=description.kinds,
        velocity_limits=tuple(float(v) for v in v_limits),
        position_limits=tuple((float(lo), float(up))
                              for lo, up in zip(description.lower, description.upper)),
        locked_joints=description.locked_joints,
        locked_positions=tuple(float(p) for p in description.locked_positions),
        angle_indices=tuple(i for i, k in enumerate(description.kinds) if k == 'continuous'),
        upright_index=upright_index,
        target_position_index=2 * n if target_position is not None else None,
        target_orientation_index=arm.orientation_index,
        target_orientation=None if target_orientation is None else
        tuple(float(c) for c in _quaternion(target_orientation)),  # type: ignore[arg-type]
        goal_joints=tuple((j, i, n + i) for i, j in enumerate(description.joint_names)),
        cost_weights=weights, compiled=model, arm=arm,
        joint_limits=limits if joint_limits else None)


__all__ = ['INERTIA_PARAMS', 'compiled_model', 'urdf_task']
