"""The named cost weights of a URDF task and the one function that turns them into Q, R, Qf.

A URDF task (:mod:`i2c_ros.tasks.robots.urdf`) states its cost (method section 1) by six
numbers, :class:`CostWeights`::

    J = sum_t  w_q |q - q*|^2 + w_v |v - v*|^2 + w_p |p - p*|^2 + w_o |r - r*|^2
               + sum_i w_u (u_i - u*_i)^2 / u_max_i^2
        + terminal: the same state terms times ``terminal_scale``

over the features ``phi = [q; v; p; r; c]`` (``p`` the frame's position, ``r`` its
orientation feature and ``c`` the joint-limit features, each present only where the task
has them; ``c`` weighs ``limit_weight`` each, in ``Qf`` times ``terminal_scale``).
:func:`weight_matrices` is the only place that builds ``Q``, ``R`` and ``Qf`` from these
numbers: the task's construction and the live weights of the planner
(:func:`i2c_ros.planner.weights.apply_weights`) both call it, so the two cannot drift.
The orientation weight counts only while the task has an orientation goal
(``orientation_active``): a position-only goal leaves the orientation cost at zero.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields, replace

import numpy as np

Array = np.ndarray
WEIGHT_NAMES = ('position_weight', 'orientation_weight', 'joint_weight', 'velocity_weight',
                'torque_weight', 'terminal_scale')
"""The weights by the names the task arguments and the planner's parameters give them."""


class WeightError(ValueError):
    """A cost weight that cannot be used (one line naming it and the reason)."""


@dataclass(frozen=True)
class CostWeights:
    """The six numbers of a URDF task's cost (module docstring), each finite and >= 0.

    ``limit_weight``: the weight of the joint-limit features
    (:mod:`i2c_ros.tasks.robots.joint_limits`), 0 for a task without them; fixed when
    the task is built (not one of the :data:`WEIGHT_NAMES`, so not a live weight).
    """

    position_weight: float = 0.0
    orientation_weight: float = 0.0
    joint_weight: float = 0.0
    velocity_weight: float = 1.0
    torque_weight: float = 1.0
    terminal_scale: float = 10.0
    limit_weight: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            object.__setattr__(self, f.name, checked_weight(f.name, getattr(self, f.name)))

    def updated(self, changes: Mapping[str, object]) -> CostWeights:
        """A copy with ``changes`` (names of :data:`WEIGHT_NAMES`) applied, validated."""
        unknown = sorted(set(changes) - set(WEIGHT_NAMES))
        if unknown:
            raise WeightError(f'unknown cost weights {unknown}; the weights are '
                              f'{", ".join(WEIGHT_NAMES)}')
        return replace(self, **changes)  # type: ignore[arg-type]

    def values(self) -> dict[str, float]:
        """The weights by name."""
        return {name: float(getattr(self, name)) for name in WEIGHT_NAMES}


def checked_weight(name: str, value: object) -> float:
    """``value`` as a finite number >= 0, else :class:`WeightError` naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise WeightError(f'{name} must be a number, got {value!r}')
    number = float(value)
    if not np.isfinite(number) or number < 0.0:
        raise WeightError(f'{name} must be finite and >= 0, got {value!r}')
    return number


def weight_matrices(weights: CostWeights, n: int, u_max: Array, n_position: int,
                    n_orientation: int, orientation_active: bool
                    ) -> tuple[Array, Array, Array]:
    """``(Q, R, Qf)`` of the cost (module docstring) for ``n`` joints.

    ``u_max``: the actuated inputs' limits; ``n_position`` and ``n_orientation``: the
    sizes of the frame's position and orientation features in ``phi`` (0 without them);
    ``orientation_active``: whether the orientation weight counts (an orientation goal).
    A positive ``limit_weight`` weighs the ``2 n`` joint-limit features after them.
    """
    w = weights
    orientation = w.orientation_weight if orientation_active else 0.0
    state_w = np.concatenate([np.full(n, w.joint_weight), np.full(n, w.velocity_weight),
                              np.full(n_position, w.position_weight),
                              np.full(n_orientation, orientation),
                              np.full(2 * n if w.limit_weight > 0.0 else 0, w.limit_weight)])
    hi = np.asarray(u_max, dtype=float)
    return (np.diag(state_w), np.diag(w.torque_weight / hi ** 2),
            w.terminal_scale * np.diag(state_w))


__all__ = ['CostWeights', 'WEIGHT_NAMES', 'WeightError', 'checked_weight', 'weight_matrices']
