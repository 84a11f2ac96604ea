"""Joint position and velocity limits as constraint features of the cost (method sections 1, 2).

A URDF task with ``joint_limits`` (the default) appends to its features ``phi`` one
position and one velocity feature per joint, :func:`~.symbolic.limit_features`::

    c_q = hinge(q - b_up) - hinge(b_lo - q),    c_v = hinge(v - b_v) - hinge(-b_v - v)

with ``hinge(d) = max(d, 0)``, target 0 and weight ``limit_weight``: a squared hinge
``w d^2`` on the violation ``d`` of each bound. In the E-step (method section 2, step 2)
the feature is a Kalman measurement that is exactly zero, with a zero Jacobian, inside
the bounds, so a plan that stays inside is planned as without limits, and a stiff one
(``w`` large against the goal's weights) past them; the quadrature rules see the hinge
at their sigma points, so a spread-out state is pushed in before its mean reaches the
bound. The M-step does not count these features as observations (they are constraints,
not Gaussian likelihoods; :attr:`~i2c_ros.tasks.task.Task.constraint_features`).

Bounds: ``b_lo = lower + margin``, ``b_up = upper - margin`` (``limit_margin`` in rad or
m) and ``b_v = velocity`` (the URDF's, or ``v_max``), each tightened further by the
chance margins of :func:`chance_margins` (``limit_confidence``):
``z_p sigma`` for a one-sided limit, ``z_p = Phi^-1(p)``, ``sigma`` the posterior
marginal's standard deviation, so that a Gaussian state with that ``sigma`` and its mean
on the tightened bound holds the limit with probability ``p``. The features are the
same function at every step, so the tightening applied is the largest over the horizon
per joint (:func:`horizon_margins`), which holds at every step;
:func:`violation_probability` reports the planned probability per step and joint.
:func:`tightened` gives the task with new chance margins without recompiling (the bounds
are entries of the parameter vector ``p``).
"""
from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from scipy.special import ndtr, ndtri

from i2c_ros.tasks.task import Task
from i2c_ros.tasks.validation import TaskError

Array = np.ndarray
LIMIT_WEIGHT = 1e4
"""The default ``limit_weight`` (per rad^2, m^2 or (rad/s)^2 of violation), the reach's
``position_weight``: soft enough that the example arms' linearised solves still converge
(at 1e6 four of six stop 0.03-0.9 m short in 40 iterations, docs/results/limits.md);
a task that must stay inside gives a stiffer one (:data:`STIFF_LIMIT_WEIGHT`)."""
STIFF_LIMIT_WEIGHT = 1e6
"""A ``limit_weight`` that keeps a plan pushed against a bound within about 1e-3 rad of it
under a ``position_weight`` of 1e4 (:func:`~.shipped.ur5_reach_limited`)."""
Rebuild = Callable[[Array], tuple[Any, Any, Any]]


@dataclass(frozen=True)
class JointLimits:
    """The joint limits of a URDF task and where their features sit in ``phi``.

    ``lower``, ``upper`` and ``velocity`` per joint (``inf``: none), ``margin`` (the
    positions' ``limit_margin``), ``confidence`` (``limit_confidence``, ``None``: no
    chance constraint), ``index`` (the first of the ``2 n`` features in ``phi``),
    ``chance_position`` and ``chance_velocity`` (the chance margins applied now, per
    joint) and ``rebuild`` (parameters to ``(compiled model, dynamics, phi)``).
    """

    lower: Array
    upper: Array
    velocity: Array
    margin: float
    confidence: float | None
    index: int
    chance_position: Array
    chance_velocity: Array
    rebuild: Rebuild | None = field(default=None, compare=False, repr=False)

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.lower.size)

    @property
    def size(self) -> int:
        """Number of limit features in ``phi`` (a position and a velocity one per joint)."""
        return 2 * self.n

    def bounds(self) -> tuple[Array, Array, Array]:
        """The features' ``(b_lo, b_up, b_v)`` (module docstring)."""
        lo = self.lower + self.margin + self.chance_position
        up = self.upper - self.margin - self.chance_position
        return lo, up, np.maximum(self.velocity - self.chance_velocity, 0.0)


def _pair(name: str, value: Sequence[float]) -> tuple[float, float]:
    out = np.asarray(value, dtype=float)
    if out.shape != (2,) or np.any(np.isnan(out)):
        raise TaskError(f'position_limits of {name} must be (lower, upper), got {value!r}')
    return float(out[0]), float(out[1])


def overridden(names: Sequence[str], lower: Array, upper: Array,
               changes: Mapping[str, Sequence[float]] | None) -> tuple[Array, Array]:
    """``(lower, upper)`` with the ``position_limits`` given by joint name; lower <= upper."""
    lo, up = np.array(lower, dtype=float), np.array(upper, dtype=float)
    for name, value in (changes or {}).items():
        if name not in names:
            raise TaskError(f'position_limits names {name!r}, not a planned joint of '
                            f'{list(names)}')
        i = list(names).index(name)
        lo[i], up[i] = _pair(name, value)
        if not lo[i] <= up[i]:
            raise TaskError(f'position_limits of {name}: lower {lo[i]:g} > upper {up[i]:g}')
    return lo, up


def check_options(margin: float, confidence: float | None, weight: float) -> None:
    """One :class:`TaskError` line for a ``limit_margin``, ``limit_confidence`` or weight."""
    if not np.isfinite(margin) or margin < 0.0:
        raise TaskError(f'limit_margin must be finite and >= 0 (rad or m), got {margin!r}')
    if confidence is not None and not 0.0 < confidence < 1.0:
        raise TaskError(f'limit_confidence must lie in (0, 1), got {confidence!r}')
    if not np.isfinite(weight) or weight <= 0.0:
        raise TaskError(f'limit_weight must be finite and > 0, got {weight!r}')


def check_start(names: Sequence[str], q0: Array, lower: Array, upper: Array,
                margin: float) -> None:
    """One :class:`TaskError` line when ``q0`` is past a bound or the margin closes one."""
    for name, q, lo, up in zip(names, q0, lower + margin, upper - margin):
        if lo > up:
            raise TaskError(f'limit_margin {margin:g} closes the limits of {name} '
                            f'[{lo - margin:g}, {up + margin:g}]')
        if not lo <= q <= up:
            raise TaskError(f'the start position {q:g} of {name} violates its limits '
                            f'[{lo:g}, {up:g}] (with limit_margin {margin:g})')


def features(x: Array, bounds: tuple[Array, Array, Array]) -> Array:
    """:func:`~.symbolic.limit_features` on arrays ``(..., 2 n)`` (the Pinocchio path)."""
    n = x.shape[-1] // 2
    lo, up, speed = bounds
    q, v = x[..., :n], x[..., n:]
    with np.errstate(invalid='ignore'):
        c_q = np.maximum(q - up, 0.0) - np.maximum(lo - q, 0.0)
        c_v = np.maximum(v - speed, 0.0) - np.maximum(-speed - v, 0.0)
    return np.concatenate([c_q, c_v], axis=-1)


def jacobian(x: Array, bounds: tuple[Array, Array, Array]) -> Array:
    """``d c / d x`` of :func:`features` at one state (``(2 n, 2 n)``, diagonal)."""
    n = x.shape[-1] // 2
    lo, up, speed = bounds
    q, v = x[:n], x[n:]
    slope = np.concatenate([((q > up) | (q < lo)), ((v > speed) | (v < -speed))])
    return np.diag(slope.astype(float))


def chance_margins(std: Array, confidence: float) -> Array:
    """``z_p sigma``: the tightening of a one-sided limit for probability ``p`` (module doc).

    With the mean on the tightened bound ``b - z_p sigma``, ``P(x <= b) = Phi(z_p) = p``.
    """
    return np.asarray(ndtri(float(confidence)) * np.asarray(std, dtype=float))


def horizon_margins(state_cov: Array, confidence: float) -> tuple[Array, Array]:
    """Per joint, the largest chance margin over the steps of ``state_cov (T, 2 n, 2 n)``.

    ``(positions, velocities)``; a margin is never negative (``p < 0.5`` loosens nothing).
    """
    std = np.sqrt(np.clip(np.diagonal(state_cov, axis1=-2, axis2=-1), 0.0, None))
    margins = np.maximum(chance_margins(std, confidence), 0.0).max(axis=0)
    n = margins.size // 2
    return margins[:n], margins[n:]


def violation_probability(mean: Array, std: Array, lower: Array | float,
                          upper: Array | float) -> Array:
    """``P(x < lower) + P(x > upper)`` under ``N(mean, std^2)``, elementwise.

    A zero ``std`` gives 0 or 1 (the mean inside or past a bound).
    """
    mean, std = np.asarray(mean, dtype=float), np.asarray(std, dtype=float)
    with np.errstate(divide='ignore', invalid='ignore'):
        below = ndtr((lower - mean) / std)
        above = ndtr((mean - upper) / std)
    below = np.where(std > 0.0, below, (mean < lower).astype(float))
    above = np.where(std > 0.0, above, (mean > upper).astype(float))
    return np.asarray(np.nan_to_num(below, nan=0.0) + np.nan_to_num(above, nan=0.0))


def planned_violation(limits: JointLimits, state_mean: Array, state_cov: Array
                      ) -> tuple[Array, Array]:
    """Per step and joint, the planned probability of violating the URDF limit.

    ``(positions (T, n), velocities (T, n))`` from the posterior marginals
    ``state_mean (T, 2 n)`` and ``state_cov (T, 2 n, 2 n)``, against the limits themselves
    (not the tightened bounds); their maximum over the steps is what a replan reports.
    """
    n = limits.n
    std = np.sqrt(np.clip(np.diagonal(state_cov, axis1=-2, axis2=-1), 0.0, None))
    positions = violation_probability(state_mean[:, :n], std[:, :n], limits.lower,
                                      limits.upper)
    velocities = violation_probability(state_mean[:, n:], std[:, n:], -limits.velocity,
                                       limits.velocity)
    return positions, velocities


def tightened(task: Task, position: Array, velocity: Array) -> Task:
    """``task`` with the chance margins ``position`` and ``velocity`` (per joint) applied.

    The bounds are entries of the model's parameters: the compiled code is reused.
    """
    limits = task.joint_limits
    if not isinstance(limits, JointLimits) or limits.rebuild is None:
        raise TaskError(f'task {task.name!r} has no joint-limit features')
    new = replace(limits, chance_position=np.asarray(position, dtype=float),
                  chance_velocity=np.asarray(velocity, dtype=float))
    model, dynamics, phi = limits.rebuild(np.asarray(new.bounds()))
    return task.with_options(compiled=model, dynamics=dynamics, phi=phi, phi_T=phi,
                             joint_limits=new)


__all__ = ['JointLimits', 'LIMIT_WEIGHT', 'STIFF_LIMIT_WEIGHT', 'chance_margins',
           'check_options', 'check_start', 'features', 'horizon_margins', 'jacobian',
           'overridden', 'planned_violation', 'tightened', 'violation_probability']
