"""The robot's step and features as CasADi expressions, for C code (method sections 3 and 7).

The ``pin`` wheel has no CasADi bindings, so Pinocchio's articulated-body algorithm
(Featherstone's ABA, in Pinocchio's conventions: spatial motion ``[v; w]``, force
``[f; n]``, body-frame recursion, base acceleration ``-g``) is written here once on
CasADi ``SX`` over the model Pinocchio parsed (:class:`~.description.Robot`); the tests
check it against ``pinocchio.aba`` and ``pinocchio.computeABADerivatives`` to 1e-9.
The bodies' inertial parameters, damping, friction, gravity, ``dt`` and the input
limits are symbols (the parameter vector ``p`` of :mod:`i2c_ros.tasks.model`), so a
simulator with a mass or damping mismatch runs the same machine code.

Step (semi-implicit Euler, inputs clipped inside, method section 7)::

    tau = B clip(u, u_min, u_max) - damping v - friction tanh(v / eps)
    d   = damping + friction (1 - tanh(v / eps)^2) / eps      (d tau_dissipative / d v)
    v'  = soft_bound(v + dt ABA_{armature + c dt d}(q, v, tau), v_max),   q' = q + dt v'

``ABA_a`` is the articulated-body algorithm with ``a`` added to each joint's articulated
inertia ``D_i = S_i' U_i`` (Pinocchio's ``model.armature``): it solves
``(M(q) + diag(a)) qdd = tau - h(q, v)``. The armature (rotor inertia reflected through
the gearbox) enters so. With ``c = 1`` (``implicit``) the dissipative torques are
linearly implicit: ``(M + diag(armature) + dt diag(d)) (v' - v) = dt (tau - h)``, backward
Euler for the viscous damping, one Newton step for the smoothed Coulomb friction, stable
for any ``dt``; with ``c = 0`` they are explicit, which diverges once
``dt d_j / M_jj > 2`` (light joints with URDF damping or friction).

``soft_bound`` is the identity up to ``v_max`` and then saturates smoothly (and strictly
increasing) towards ``2 v_max``; default ``v_max = inf``. It stands in for the actuators'
speed limits: without it the explicit step diverges (velocity-squared terms) at the far
sigma points of a closed loop that spreads, as the double pendulum's does. A hard clip
would give every sigma point beyond it the same velocity, and a singular prediction.

Features ``phi(x) = [q; v; p_frame(q); r_frame(q); c(x)]`` (the frame's position in the
base frame, when a frame is given, its orientation feature :func:`orientation_feature`,
when an orientation is asked, and the joint-limit features :func:`limit_features`, when
the task has joint limits); the task's weights pick the joint-space goal, the
end-effector goal, the regularisation and the limits (method section 1).
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from i2c_ros.tasks.robots.description import Robot

Array = np.ndarray
Sym = Any  # a CasADi SX or DM expression (the two mix freely in the algebra below)
INERTIA_PARAMS = 10
IMPLICIT = 5  # index of c in p: 1 for linearly implicit dissipative torques, 0 explicit
HEADER = 6    # dt, gravity (3), friction_eps, c


@dataclass(frozen=True)
class Layout:
    """Where each quantity lives in the parameter vector ``p``."""

    nj: int
    nu: int

    @property
    def u_min(self) -> slice:
        """Lower input limits."""
        return slice(HEADER, HEADER + self.nu)

    @property
    def u_max(self) -> slice:
        """Upper input limits."""
        return slice(HEADER + self.nu, HEADER + 2 * self.nu)

    def _joint_slice(self, k: int) -> slice:
        start = HEADER + 2 * self.nu + k * self.nj
        return slice(start, start + self.nj)

    @property
    def damping(self) -> slice:
        """Viscous joint damping (N m s / rad)."""
        return self._joint_slice(0)

    @property
    def friction(self) -> slice:
        """Coulomb joint friction (N m), smoothed by ``tanh(v / eps)``."""
        return self._joint_slice(1)

    @property
    def v_max(self) -> slice:
        """Velocity bounds of the step (``inf``: none)."""
        return self._joint_slice(2)

    @property
    def armature(self) -> slice:
        """Armature (reflected rotor inertia, kg m^2 or kg) of every joint."""
        return self._joint_slice(3)

    @property
    def inertia(self) -> slice:
        """Dynamic parameters of every body, ``INERTIA_PARAMS`` each."""
        start = HEADER + 2 * self.nu + 4 * self.nj
        return slice(start, start + INERTIA_PARAMS * self.nj)

    def _limit_slice(self, k: int) -> slice:
        start = HEADER + 2 * self.nu + (4 + INERTIA_PARAMS + k) * self.nj
        return slice(start, start + self.nj)

    @property
    def limit_lower(self) -> slice:
        """Lower position bounds of the limit features (``-inf``: none)."""
        return self._limit_slice(0)

    @property
    def limit_upper(self) -> slice:
        """Upper position bounds of the limit features (``inf``: none)."""
        return self._limit_slice(1)

    @property
    def limit_speed(self) -> slice:
        """Speed bounds of the limit features (``inf``: none)."""
        return self._limit_slice(2)

    @property
    def size(self) -> int:
        """Length of ``p``."""
        return HEADER + 2 * self.nu + (7 + INERTIA_PARAMS) * self.nj

    def pack(self, dt: float, gravity: Array, friction_eps: float, u_min: Array, u_max: Array,
             damping: Array, friction: Array, inertia: Array, v_max: Array | None = None,
             armature: Array | None = None, implicit: bool = False,
             bounds: tuple[Array, Array, Array] | None = None) -> Array:
        """The parameter vector ``p`` (``c = 1``: linearly implicit dissipation).

        ``p = [dt, g (3), eps, c, u_min, u_max, damping, friction, v_max, armature,
        inertia, limit_lower, limit_upper, limit_speed]`` (module docstring); ``bounds``:
        the limit features' ``(lower, upper, speed)`` (default none: infinite).
        """
        p = np.empty(self.size)
        p[0], p[1:4], p[4], p[IMPLICIT] = dt, gravity, friction_eps, float(bool(implicit))
        p[self.u_min], p[self.u_max] = u_min, u_max
        p[self.damping], p[self.friction] = damping, friction
        p[self.v_max] = np.inf if v_max is None else v_max
        p[self.armature] = 0.0 if armature is None else armature
        p[self.inertia] = np.asarray(inertia, dtype=float).ravel()
        lower, upper, speed = (-np.inf, np.inf, np.inf) if bounds is None else bounds
        p[self.limit_lower], p[self.limit_upper], p[self.limit_speed] = lower, upper, speed
        return p


def soft_bound(v: Sym, a: Sym) -> Sym:
    """``v`` for ``|v| <= a``, else ``sign(v) (a + a tanh((|v| - a) / a))`` (C1, increasing)."""
    excess = ca.fmax(ca.fabs(v) - a, 0.0)
    return ca.if_else(ca.fabs(v) <= a, v, ca.sign(v) * (a + a * ca.tanh(excess / a)))


def hinge(d: Sym) -> Sym:
    """``max(d, 0)``: the violation ``d`` of a bound where it is violated, else 0."""
    return ca.fmax(d, 0.0)


def limit_features(q: Sym, v: Sym, p: Sym, layout: Layout) -> Sym:
    """The joint-limit features ``[c_q; c_v]`` (:mod:`.joint_limits`), one of each per joint.

    ``c_q = hinge(q - upper) - hinge(lower - q)`` and ``c_v = hinge(v - speed) -
    hinge(-speed - v)`` on the bounds in ``p`` (:attr:`Layout.limit_lower` and the
    others): zero, with a zero Jacobian, inside the bounds, the signed violation past
    them; with the target 0 and weight ``w`` each adds the squared hinge ``w d^2`` to the
    cost (method section 1). CasADi's derivative of ``fmax`` is the exact one away from
    the bound.
    """
    lower, upper, speed = (p[s] for s in (layout.limit_lower, layout.limit_upper,
                                          layout.limit_speed))
    c_q = hinge(q - upper) - hinge(lower - q)
    c_v = hinge(v - speed) - hinge(-speed - v)
    return ca.vertcat(c_q, c_v)


def _skew(a: Sym) -> Sym:
    return ca.vertcat(ca.horzcat(0, -a[2], a[1]), ca.horzcat(a[2], 0, -a[0]),
                      ca.horzcat(-a[1], a[0], 0))


def _rotation(axis: Sequence[float], angle: Sym) -> Sym:
    """Rodrigues: rotation by ``angle`` about the unit ``axis``."""
    a = ca.DM(list(axis))
    c, s = ca.cos(angle), ca.sin(angle)
    return c * ca.DM.eye(3) + s * _skew(a) + (1 - c) * ca.mtimes(a, a.T)


def _motion_from_parent(R: Sym, t: Sym) -> Sym:
    """The 6x6 map of a parent's spatial motion into the child frame (``liMi.actInv``)."""
    RT = R.T
    return ca.vertcat(ca.horzcat(RT, -ca.mtimes(RT, _skew(t))),
                      ca.horzcat(ca.SX.zeros(3, 3), RT))


def _cross_motion(m: Sym) -> Sym:
    """``m x`` on motions: ``[[w^, v^], [0, w^]]`` for ``m = [v; w]``."""
    v, w = m[:3], m[3:]
    return ca.vertcat(ca.horzcat(_skew(w), _skew(v)), ca.horzcat(ca.SX.zeros(3, 3), _skew(w)))


def _spatial_inertia(pi: Sym) -> Sym:
    """The 6x6 inertia of dynamic parameters ``[m, h, Ixx, Ixy, Iyy, Ixz, Iyz, Izz]``."""
    m, h = pi[0], pi[1:4]
    inertia = ca.vertcat(ca.horzcat(pi[4], pi[5], pi[7]), ca.horzcat(pi[5], pi[6], pi[8]),
                         ca.horzcat(pi[7], pi[8], pi[9]))
    return ca.vertcat(ca.horzcat(m * ca.SX.eye(3), -_skew(h)), ca.horzcat(_skew(h), inertia))


def _joint(robot: Robot, i: int, q: Sym) -> tuple[Sym, Sym, Sym]:
    """``(R, t, S)`` of joint ``i`` at position ``q``: placement times the joint's motion."""
    Rp, tp = ca.DM(robot.rotations[i]), ca.DM(robot.translations[i])
    axis = ca.DM(list(robot.axes[i]))
    if robot.kinds[i] == 'prismatic':
        return Rp, tp + ca.mtimes(Rp, axis * q), ca.vertcat(axis, ca.DM.zeros(3))
    return ca.mtimes(Rp, _rotation(robot.axes[i], q)), tp, ca.vertcat(ca.DM.zeros(3), axis)


def aba(robot: Robot, q: Sym, v: Sym, tau: Sym, gravity: Sym, inertia: Sym,
        armature: Sym | None = None, armed: set[int] | None = None) -> Sym:
    """Joint accelerations of the articulated-body algorithm (module docstring).

    ``armature[i]`` is added to the ``D_i`` of each joint ``i`` in ``armed`` (default:
    every joint), Pinocchio's ``model.armature``.
    """
    n = robot.nj
    X: list[Sym] = []
    S: list[Sym] = []
    vel: list[Sym] = []
    c: list[Sym] = []
    Y: list[Sym] = []
    pA: list[Sym] = []
    for i in range(n):
        R, t, Si = _joint(robot, i, q[i])
        Xi = _motion_from_parent(R, t)
        vi = Si * v[i] if robot.parents[i] < 0 else ca.mtimes(Xi, vel[robot.parents[i]]) \
            + Si * v[i]
        Ii = _spatial_inertia(inertia[INERTIA_PARAMS * i: INERTIA_PARAMS * (i + 1)])
        X.append(Xi)
        S.append(Si)
        vel.append(vi)
        c.append(ca.mtimes(_cross_motion(vi), Si * v[i]))
        Y.append(Ii)
        pA.append(-ca.mtimes(_cross_motion(vi).T, ca.mtimes(Ii, vi)))
    U: list[Sym] = [None] * n
    D: list[Sym] = [None] * n
    u: list[Sym] = [None] * n
    for i in range(n - 1, -1, -1):
        U[i] = ca.mtimes(Y[i], S[i])
        D[i] = ca.mtimes(S[i].T, U[i])
        if armature is not None and (armed is None or i in armed):
            D[i] = D[i] + armature[i]
        u[i] = tau[i] - ca.mtimes(S[i].T, pA[i])
        parent = robot.parents[i]
        if parent >= 0:
            Ia = Y[i] - ca.mtimes(U[i], U[i].T) / D[i]
            pa = pA[i] + ca.mtimes(Ia, c[i]) + U[i] * u[i] / D[i]
            Y[parent] = Y[parent] + ca.mtimes([X[i].T, Ia, X[i]])
            pA[parent] = pA[parent] + ca.mtimes(X[i].T, pa)
    base = ca.vertcat(-gravity, ca.SX.zeros(3))
    acc: list[Sym] = []
    qdd = []
    for i in range(n):
        parent = robot.parents[i]
        ai = ca.mtimes(X[i], base if parent < 0 else acc[parent]) + c[i]
        qddi = (u[i] - ca.mtimes(U[i].T, ai)) / D[i]
        acc.append(ai + S[i] * qddi)
        qdd.append(qddi)
    return ca.vertcat(*qdd)


def _chain_placement(robot: Robot, q: Sym, joint: int) -> tuple[Sym, Sym]:
    """``(R, t)`` of joint ``joint``'s frame in the base frame at positions ``q``."""
    chain = []
    j = joint
    while j >= 0:
        chain.append(j)
        j = robot.parents[j]
    R_o: Sym = ca.DM.eye(3)
    t_o: Sym = ca.DM.zeros(3)
    for i in reversed(chain):
        R, t, _ = _joint(robot, i, q[i])
        t_o = t_o + ca.mtimes(R_o, t)
        R_o = ca.mtimes(R_o, R)
    return R_o, t_o


def frame_position(robot: Robot, q: Sym, joint: int, t_f: Array) -> Sym:
    """Position in the base frame of the point ``t_f`` of joint ``joint``'s frame."""
    R_o, t_o = _chain_placement(robot, q, joint)
    return t_o + ca.mtimes(R_o, ca.DM(t_f))


def orientation_feature(robot: Robot, q: Sym, joint: int, R_f: Array) -> Sym:
    """``vec(R) / sqrt(2)`` (column-major, nine entries) of the frame's rotation ``R``.

    ``R = R_joint(q) R_f`` in the base frame, ``R_f`` the frame's rotation in joint
    ``joint``'s frame. Against a target ``R*`` (its feature in ``z_target``) the cost
    ``w |r - r*|^2 = (w / 2) |R - R*|_F^2 = 4 w sin^2(theta / 2) = w theta^2 (1 + O(theta^2))``,
    ``theta`` the angle of ``R*' R``: the weight is per rad^2 near the goal, as the
    position's is per m^2. Chosen over the log map because the feature is a polynomial
    in the joints' sines and cosines: smooth everywhere, its Jacobian exact from the same
    algorithmic derivative as the position's and finite at the target (the log map's
    ``theta / (2 sin theta)`` is ``0/0`` there and singular at ``theta = pi``), and the
    target enters linearly through ``z_target``, so a new orientation goal changes no
    code. The cost is quadratic in ``theta`` near the goal and bounded (``4 w``) far
    from it.
    """
    R_o, _ = _chain_placement(robot, q, joint)
    return ca.reshape(ca.mtimes(R_o, ca.DM(R_f)), 9, 1) / np.sqrt(2.0)


def armed_joints(layout: Layout, params: Array) -> tuple[int, ...]:
    """The joints whose ``D_i`` carries a term at the parameters ``params``.

    Those with a nonzero armature, or with nonzero damping or friction under the
    implicit dissipation (``c = 1``).
    """
    armature, damping, friction = (params[s] for s in
                                   (layout.armature, layout.damping, layout.friction))
    implicit = params[IMPLICIT] != 0.0
    return tuple(int(j) for j in np.flatnonzero(
        (armature != 0.0) | (implicit & ((damping != 0.0) | (friction != 0.0)))))


@dataclass(frozen=True)
class Expressions:
    """Symbols and expressions of the step ``f(x, u, p)`` and the features ``phi(x, p)``."""

    x: Sym
    u: Sym
    p: Sym
    step: Sym
    features: Sym


def expressions(robot: Robot, actuated: Sequence[int], point: tuple[int, Array] | None,
                armed: Sequence[int] = (), rotation: Array | None = None,
                limits: bool = False) -> Expressions:
    """The step and features of ``robot`` (module docstring).

    ``actuated``: the joint index of each input; ``point``: ``(joint, position in the
    joint's frame)`` of the end-effector point, or ``None`` for joint-space features only;
    ``armed``: the joints whose ``D_i`` gets the armature and implicit-dissipation term
    (:func:`armed_joints`), the others' stays ``S_i' U_i``, as the same floating-point
    operations as a model without that term; ``rotation``: the frame's rotation in the
    point's joint frame, for the orientation feature (:func:`orientation_feature`) after
    the position, or ``None`` for none; ``limits``: the joint-limit features
    (:func:`limit_features`) last.
    """
    n, nu = robot.nj, len(actuated)
    layout = Layout(n, nu)
    x, u, p = ca.SX.sym('x', 2 * n), ca.SX.sym('u', nu), ca.SX.sym('p', layout.size)
    q, v = x[:n], x[n:]
    uc = ca.fmin(ca.fmax(u, p[layout.u_min]), p[layout.u_max])
    tau = ca.SX.zeros(n)
    for k, j in enumerate(actuated):
        tau[j] = uc[k]
    th = ca.tanh(v / p[4])
    tau = tau - p[layout.damping] * v - p[layout.friction] * th
    armature = ca.SX.zeros(n)
    for j in armed:
        dissipation = p[layout.damping][j] + p[layout.friction][j] * (1 - th[j] * th[j]) / p[4]
        armature[j] = p[layout.armature][j] + p[IMPLICIT] * p[0] * dissipation
    qdd = aba(robot, q, v, tau, p[1:4], p[layout.inertia], armature, set(armed))
    v_next = soft_bound(v + p[0] * qdd, p[layout.v_max])
    step = ca.vertcat(q + p[0] * v_next, v_next)
    parts = [q, v]
    if point is not None:
        parts.append(frame_position(robot, q, *point))
        if rotation is not None:
            parts.append(orientation_feature(robot, q, point[0], rotation))
    if limits:
        parts.append(limit_features(q, v, p, layout))
    return Expressions(x, u, p, step, ca.vertcat(*parts))
