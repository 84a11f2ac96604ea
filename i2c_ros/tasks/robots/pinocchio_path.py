"""The robot's step and features through Pinocchio's Python API (the plain solver path).

The same model as :mod:`.symbolic` (method section 7: semi-implicit Euler on the
forward dynamics, inputs clipped, damping and smoothed friction), evaluated point by
point with ``pinocchio.aba`` and ``pinocchio.framesForwardKinematics``: the reference
the compiled model is tested against, and the path for a task built with
``compiled=False`` (no C compiler). As in :mod:`.native`, a linearisation stencil
(method section 3) is answered from Pinocchio's analytical derivatives
(``computeABADerivatives``, the frame Jacobian) at its centre. The armature and, for the
linearly implicit dissipation, ``dt d(v)`` are Pinocchio's ``model.armature`` at each
point; the Jacobian adds the chain rule through ``d(v)``
(``d qdd / d a_j = -(M + diag(a))^-1 e_j qdd_j``).
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from i2c_ros.tasks.robots import joint_limits
from i2c_ros.tasks.robots.description import Robot, pinocchio
from i2c_ros.tasks.robots.native import TANGENT_TOL
from i2c_ros.tasks.robots.symbolic import IMPLICIT, INERTIA_PARAMS, Layout

Array = np.ndarray


def _soft_bound(v: Array, a: Array) -> Array:
    """:func:`~.symbolic.soft_bound` on arrays."""
    with np.errstate(invalid='ignore'):
        beyond = np.sign(v) * (a + a * np.tanh((np.abs(v) - a) / a))
    return np.asarray(np.where(np.abs(v) <= a, v, beyond))


def _tangent_rows(z: Array) -> Array | None:
    """Per row: ``-1`` the centre (last row), ``j`` one small change in ``j``; else None."""
    B = z.shape[0]
    if B < 3 or B % 2 == 0:
        return None
    c = z[-1]
    diff = z != c
    count = diff.sum(axis=1)
    scale = np.maximum(1.0, np.abs(c))
    small = np.all(np.where(diff, np.abs(z - c) <= TANGENT_TOL * scale, True), axis=1)
    if not np.all((count <= 1) & small):
        return None
    return np.where(count == 0, -1, np.argmax(diff, axis=1))


class PinocchioModel:
    """Batched ``f(x, u)`` and ``phi(x)`` of a robot at parameters ``p`` (module docstring)."""

    def __init__(self, robot: Robot, actuated: Sequence[int], point: tuple[int, Array] | None,
                 params: Array, tangent: bool = True, rotation: Array | None = None,
                 limits: bool = False) -> None:
        pin = pinocchio()
        self.pin, self.robot = pin, robot
        self.layout = Layout(robot.nj, len(actuated))
        self.actuated = np.asarray(actuated, dtype=int)
        self.point = point
        self.p = np.asarray(params, dtype=float)
        self.tangent = tangent
        model = robot.model.copy()
        inertia = self.p[self.layout.inertia].reshape(robot.nj, INERTIA_PARAMS)
        for j in range(robot.nj):
            model.inertias[j + 1] = pin.Inertia.FromDynamicParameters(inertia[j])
        model.gravity.linear = self.p[1:4]
        if point is not None:
            joint, offset = point
            frame = pin.Frame('i2c_point', joint + 1, pin.SE3(np.eye(3), np.asarray(offset)),
                              pin.FrameType.OP_FRAME)
            self.frame_id = model.addFrame(frame)
        self.model, self.data = model, model.createData()
        self.rotation = None if point is None or rotation is None else np.asarray(rotation, float)
        self.limits = limits
        self.nphi = 2 * robot.nj * (2 if limits else 1) + (3 if point is not None else 0) \
            + (9 if self.rotation is not None else 0)

    def _torque(self, v: Array, u: Array) -> Array:
        L, p = self.layout, self.p
        tau = np.zeros(self.robot.nj)
        tau[self.actuated] = np.clip(u, p[L.u_min], p[L.u_max])
        return np.asarray(tau - p[L.damping] * v - p[L.friction] * np.tanh(v / p[4]))

    def _dissipation(self, v: Array) -> tuple[Array, Array]:
        """Per joint: ``d(v) = -d tau_dissipative / d v`` and its derivative ``d'(v)``."""
        L, p = self.layout, self.p
        th = np.tanh(v / p[4])
        d = p[L.damping] + p[L.friction] * (1 - th * th) / p[4]
        return d, -2.0 * p[L.friction] * th * (1 - th * th) / p[4] ** 2

    def _set_armature(self, v: Array) -> None:
        """``model.armature = armature + c dt d(v)`` (:mod:`.symbolic`)."""
        L, p = self.layout, self.p
        self.model.armature = p[L.armature] + p[IMPLICIT] * p[0] * self._dissipation(v)[0]

    def step(self, x: Array, u: Array) -> Array:
        """One step from one state and input."""
        n, dt = self.robot.nj, self.p[0]
        q, v = x[:n], x[n:]
        self._set_armature(v)
        a = self.pin.aba(self.model, self.data, self.robot.pinocchio_q(q), v,
                         self._torque(v, u))
        v_next = _soft_bound(v + dt * a, self.p[self.layout.v_max])
        return np.concatenate([q + dt * v_next, v_next])

    def step_jacobian(self, x: Array, u: Array) -> Array:
        """``d f / d [x, u]`` from ``computeABADerivatives`` (revolute and prismatic joints)."""
        n, dt, L, p = self.robot.nj, self.p[0], self.layout, self.p
        q, v = x[:n], x[n:]
        tau = self._torque(v, u)
        self._set_armature(v)
        self.pin.computeABADerivatives(self.model, self.data, self.robot.pinocchio_q(q), v, tau)
        d = self.data
        Minv = np.triu(d.Minv) + np.triu(d.Minv, 1).T
        dissipation, dissipation_dv = self._dissipation(v)
        dtau_dv = -np.diag(dissipation)
        darm_dv = -Minv * (d.ddq * p[IMPLICIT] * dt * dissipation_dv)[None, :]
        B = np.zeros((n, self.layout.nu))
        inside = (u > p[L.u_min]) & (u < p[L.u_max])
        B[self.actuated, np.arange(self.layout.nu)] = inside
        dv = dt * np.hstack([d.ddq_dq, d.ddq_dv + Minv @ dtau_dv + darm_dv, Minv @ B])
        dv[:, n:2 * n] += np.eye(n)
        raw, bound = v + dt * d.ddq, p[L.v_max]
        beyond = np.abs(raw) > bound
        slope = np.ones(n)
        slope[beyond] = 1.0 / np.cosh((np.abs(raw[beyond]) - bound[beyond]) / bound[beyond]) ** 2
        dv = slope[:, None] * dv
        dq = dt * dv
        dq[:, :n] += np.eye(n)
        return np.vstack([dq, dv])

    def _bounds(self) -> tuple[Array, Array, Array]:
        """The limit features' bounds in ``p`` (:func:`~.symbolic.limit_features`)."""
        L = self.layout
        return self.p[L.limit_lower], self.p[L.limit_upper], self.p[L.limit_speed]

    def phi_one(self, x: Array) -> Array:
        """Features ``[q; v; p_point; r; c]`` of one state.

        ``r``: :mod:`.symbolic`'s ``orientation_feature``, when a rotation is given;
        ``c``: the joint-limit features, when the model has them.
        """
        base = self._base_features(x)
        if not self.limits:
            return base
        return np.concatenate([base, joint_limits.features(np.asarray(x, float),
                                                           self._bounds())])

    def _base_features(self, x: Array) -> Array:
        """``[q; v; p_point; r]`` of one state."""
        n = self.robot.nj
        if self.point is None:
            return np.array(x, dtype=float)
        self.pin.framesForwardKinematics(self.model, self.data, self.robot.pinocchio_q(x[:n]))
        placement = self.data.oMf[self.frame_id]
        if self.rotation is None:
            return np.concatenate([x, placement.translation])
        R = np.asarray(placement.rotation) @ self.rotation
        return np.concatenate([x, placement.translation, R.ravel(order='F') / np.sqrt(2.0)])

    def phi_jacobian(self, x: Array) -> Array:
        """``d phi / d x`` with the point's Jacobian from ``computeFrameJacobian``."""
        n = self.robot.nj
        J = np.zeros((self.nphi, 2 * n))
        J[:2 * n] = np.eye(2 * n)
        if self.limits:
            J[-2 * n:] = joint_limits.jacobian(np.asarray(x, float), self._bounds())
        if self.point is not None:
            pin = self.pin
            frame = pin.computeFrameJacobian(self.model, self.data,
                                             self.robot.pinocchio_q(x[:n]), self.frame_id,
                                             pin.LOCAL_WORLD_ALIGNED)
            J[2 * n:2 * n + 3, :n] = frame[:3]
            if self.rotation is not None:
                J[2 * n + 3:2 * n + 12, :n] = self._rotation_jacobian(x, frame[3:])
        return J

    def _rotation_jacobian(self, x: Array, omega: Array) -> Array:
        """``d r / dq`` of the orientation feature ``r = vec(R) / sqrt(2)``.

        Joint ``j`` turns every column ``c`` of ``R`` by ``d c / d q_j = omega_j x c``
        (``omega_j`` its angular Jacobian, base axes).
        """
        R = self._base_features(x)[2 * self.robot.nj + 3:].reshape(3, 3, order='F')
        cols = [np.cross(omega.T, R[:, c]).T for c in range(3)]
        return np.vstack(cols)

    def dynamics(self, x: Array, u: Array) -> Array:
        """Batched step (leading axes broadcast)."""
        x, u = np.asarray(x, dtype=float), np.asarray(u, dtype=float)
        lead = np.broadcast_shapes(x.shape[:-1], u.shape[:-1])
        xb = np.broadcast_to(x, lead + x.shape[-1:]).reshape(-1, x.shape[-1])
        ub = np.broadcast_to(u, lead + u.shape[-1:]).reshape(-1, u.shape[-1])
        z = np.hstack([xb, ub])
        rows = _tangent_rows(z) if self.tangent else None
        if rows is not None:
            nx = xb.shape[1]
            f, J = self.step(xb[-1], ub[-1]), self.step_jacobian(xb[-1], ub[-1])
            out = np.array([f if j < 0 else f + J[:, j] * (z[b, j] - z[-1, j])
                            for b, j in enumerate(rows)])
            return out.reshape(lead + (nx,))
        out = np.array([self.step(xb[b], ub[b]) for b in range(xb.shape[0])])
        return out.reshape(lead + (xb.shape[1],))

    def phi(self, x: Array) -> Array:
        """Batched features."""
        x = np.asarray(x, dtype=float)
        xb = x.reshape(-1, x.shape[-1])
        rows = _tangent_rows(xb) if self.tangent else None
        if rows is not None:
            f, J = self.phi_one(xb[-1]), self.phi_jacobian(xb[-1])
            out = np.array([f if j < 0 else f + J[:, j] * (xb[b, j] - xb[-1, j])
                            for b, j in enumerate(rows)])
        else:
            out = np.array([self.phi_one(row) for row in xb])
        return out.reshape(x.shape[:-1] + (self.nphi,))
