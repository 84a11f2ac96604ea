"""How many steps of a plan each ``policy`` message carries (docs/policy.md).

A plant-side executor applies a policy message until the next one replaces it, and gives
zero effort past its last step (method section 2's controller holds for the steps it
covers only). The next message starts one replan period after the current one's start
stamp and arrives after its solve and its transport, a solve of up to one period being on
time; so the plant needs two replan periods of steps, :data:`PERIODS` cover a solve that
overruns by up to two more (a loaded machine), and :data:`MARGIN_STEPS` more steps the
transport and the timer's jitter. Steps beyond that only make the message larger
(the whole horizon of the cartpole is 500 steps, some 60 times the 25 Hz replan period):
:func:`needed_steps` is the default of the planner's ``policy_steps`` (:data:`AUTO`).
"""
from __future__ import annotations

import math

AUTO = -1
"""``policy_steps``: :func:`needed_steps` of the replan period and the task's ``dt``."""

WHOLE_HORIZON = 0
"""``policy_steps``: every step of the plan."""

PERIODS = 4
"""Replan periods of steps: the next policy's period and its solve, and two periods of overrun."""

MARGIN_STEPS = 4
"""Steps beyond :data:`PERIODS`: the transport and the replan timer's jitter."""


def needed_steps(period_s: float, dt_s: float) -> int:
    """``PERIODS ceil(period / dt) + MARGIN_STEPS``: the steps a plant may execute of a policy.

    Raises ``ValueError`` unless both are positive and finite.
    """
    if not (0.0 < period_s < math.inf and 0.0 < dt_s < math.inf):
        raise ValueError(f'replan period {period_s} s and dt {dt_s} s must be positive')
    per_period = math.ceil(period_s / dt_s - 1e-6)  # a rate written to 8 digits: whole steps
    return PERIODS * per_period + MARGIN_STEPS


def steps_to_send(setting: int, period_s: float, dt_s: float) -> int:
    """The ``steps`` of :meth:`~i2c_ros.planner.receding_horizon.Plan.message` for ``setting``.

    ``setting`` is the parameter's value: :data:`AUTO` gives :func:`needed_steps`;
    :data:`WHOLE_HORIZON` (0) or a positive count is itself (the message is cut to the
    plan's horizon). Raises ``ValueError`` below :data:`AUTO`.
    """
    if setting == AUTO:
        return needed_steps(period_s, dt_s)
    if setting < AUTO:
        raise ValueError(f'policy_steps must be >= {AUTO}, got {setting}')
    return setting


__all__ = ['AUTO', 'MARGIN_STEPS', 'PERIODS', 'WHOLE_HORIZON', 'needed_steps', 'steps_to_send']
