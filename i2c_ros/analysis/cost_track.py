"""The closed-loop cost of a run: each state scored with the input the plant held from it.

Held command
    The command the plant holds while it steps from state ``x_k`` to ``x_{k+1}``: the last
    command read before the next state ``x_{k+1}`` (for the last state, the last command of
    the bag); zero before the first command. Commands are taken as recorded (not clipped).
    In ``control_source: policy``, the simulator's applied input
    (:mod:`~i2c_ros.analysis.policy_track`) read after the state replaces it.
Closed-loop cost ``J``
    ``J = sum_k w_k c(x_k, u_k)`` with the running cost of method section 1,
    ``c(x, u) = e' blkdiag(Q, R) e``, ``e = [phi(x); u] - z*`` (``Task.features``,
    ``Task.W``, ``Task.z_target``), ``u_k`` the held command of state ``x_k`` and
    ``w_k = (stamp_{k+1} - stamp_k) / period`` the number of plant steps of length ``dt``
    that the state stands for (``w = 1`` for the last state; ``w = 0`` for a repeated or
    out-of-order stamp; ``period`` of :mod:`~i2c_ros.analysis.run_task`). When a state is
    recorded every step every ``w_k`` is 1 and ``J`` is the running part of ``Task.cost``
    of the recorded trajectory. There is no terminal term: a closed-loop run has no
    horizon. ``cost_per_second`` holds the same sum over the states in each whole second of
    plant time; ``cost_steps`` is ``sum_k w_k``.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from i2c_ros.analysis.track import Command, State, Track
from i2c_ros.tasks import Task


def running_cost(task: Task, x: np.ndarray, u: np.ndarray) -> float:
    """``c(x, u)`` of method section 1 for one state and input."""
    e = task.features(x[None, :], u[None, :])[0] - task.z_target
    return float(e @ task.W @ e)


class CostTrack(Track):
    """``J``, its steps and its per-second sums (module docstring); call :meth:`finish` last."""

    def __init__(self) -> None:
        self._pending: State | None = None
        self._held: np.ndarray | None = None
        self._applied: np.ndarray | None = None
        self._period = 1.0
        self._cost = self._steps = 0.0
        self._bins: dict[int, float] = {}

    def on_command(self, c: Command) -> None:
        """The command now held."""
        self._held = c.u

    def on_applied(self, log_ns: int, u: np.ndarray) -> None:
        """The simulator's applied input from the pending state."""
        self._applied = u

    def on_state(self, s: State) -> None:
        """Score the pending state up to this one, then hold this one."""
        self._period = s.period
        self._close(s.stamp_ns)
        self._applied = None
        self._pending = s

    def finish(self) -> None:
        """Score the last state (one step)."""
        self._close(None)
        self._pending = None

    def _close(self, next_stamp: int | None) -> None:
        """Score the pending state with the input held until ``next_stamp``."""
        if self._pending is None:
            return
        task, x, stamp = self._pending.task, self._pending.x, self._pending.stamp_ns
        u = self._applied
        if u is None:
            u = self._held if self._held is not None else np.zeros(task.nu)
        c = running_cost(task, x, u)
        b = int(math.floor(self._pending.t_plant))
        if next_stamp is None:
            weight = 1.0
        else:
            gap = (next_stamp - stamp) / 1e9
            if gap <= 0:
                return
            weight = gap / self._period
        self._cost += c * weight
        self._steps += weight
        self._bins[b] = self._bins.get(b, 0.0) + c * weight

    def bins(self) -> list[tuple[int, float]]:
        """``(second of plant time, cost)`` in time order; empty without a scored state."""
        return sorted(self._bins.items()) if self._steps > 0 else []

    def summary(self) -> dict[str, Any]:
        """The summary's cost keys (``None`` without a scored state)."""
        scored = self._steps > 0
        return {'cost': self._cost if scored else None,
                'cost_steps': self._steps if scored else None,
                'cost_per_second': [{'t_s': b, 'cost': v} for b, v in self.bins()]}


__all__ = ['CostTrack', 'running_cost']
