"""Whether a state, or a run of states, reached its task's goal: upright, or a target held.

The goal rules of every user (the bag analysis, the demo, the reliability harness, the
robot benchmarks), each written once, without ROS. A *series* is states ``(N, nx)`` with
their times ``t`` (seconds, increasing, any origin) or per-state flags on those times.

Angle convention
    :func:`wrap_angle` maps an angle to ``(-pi, pi]``: ``+-pi`` both give ``+pi``.
Upright (swing-up tasks: ``Task.upright_index``)
    A state is upright when its upright coordinate ``theta``, wrapped, has
    ``|theta| < UPRIGHT_THRESHOLD`` (:func:`upright`; :func:`angle_from_upright` is
    ``|theta|``). Upright is ``theta = 2 pi k`` (:func:`upright_angles`).
Every joint upright (:func:`joints_upright`)
    For a joint-space state ``[q; q_dot]`` (the URDF tasks): every joint position within
    ``UPRIGHT_THRESHOLD`` of upright (``q_i = 0`` mod ``2 pi``). The double pendulum's
    swing-up ends with both links up; its ``upright_index`` names the first joint only,
    so this rule is stricter than :func:`upright` there.
Time to upright (:func:`first_held`, streaming: :class:`FirstHeld`)
    The first time at which a run of consecutive upright states starts that either lasts
    at least ``UPRIGHT_HOLD_S`` (its last state at least ``UPRIGHT_HOLD_S`` after its
    first) or lasts to the end of the series; ``None`` when there is none.
Held through the end (:func:`held_to_end`)
    Every state of the last ``UPRIGHT_HOLD_S`` (``t >= t_end - UPRIGHT_HOLD_S``,
    :func:`last_second`) passes, and the series spans at least ``UPRIGHT_HOLD_S``. A
    swing-up run ends upright when its upright flags are held through the end.
Reach (URDF tasks with a Cartesian target: ``Task.target_position_index``)
    The distance of the end-effector point (``phi(x)`` at ``target_position_index``, three
    entries) from its target (``z_target`` there) is within ``REACH_TOLERANCE_M``
    (``<=``). :func:`reach`: reached (within, held through the end), the error at the last
    state and its maximum over the last ``UPRIGHT_HOLD_S``, and the time to target
    (:func:`settled_from`: the first state after which it stays within to the end).
Joint limits (URDF tasks: ``Task.position_limits``)
    :func:`joint_limit_violations`: the recorded states with a joint position past its
    limit (strictly).
"""
from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import overload

import numpy as np

from i2c_ros.tasks.task import Task

UPRIGHT_THRESHOLD = 0.2
"""Largest ``|theta|`` (rad, wrapped, exclusive) of an upright state."""
UPRIGHT_HOLD_S = 1.0
"""How long (s) a goal must hold: the time-to-upright run and the last-second window."""
REACH_TOLERANCE_M = 0.01
"""Largest distance (m, inclusive) of the end-effector point from its target."""


@overload
def wrap_angle(theta: float) -> float: ...


@overload
def wrap_angle(theta: np.ndarray) -> np.ndarray: ...


def wrap_angle(theta: float | np.ndarray) -> float | np.ndarray:
    """Angles wrapped to ``(-pi, pi]`` (a float for a float, else an array of the same shape)."""
    w = np.fmod(np.asarray(theta, dtype=float) + math.pi, 2.0 * math.pi)
    w = np.where(w <= 0.0, w + 2.0 * math.pi, w) - math.pi
    return float(w) if np.ndim(theta) == 0 else np.asarray(w)


def _upright_index(task: Task) -> int:
    if task.upright_index is None:
        raise ValueError(f'task {task.name!r} has no upright coordinate (upright_index)')
    return task.upright_index


def angle_from_upright(task: Task, states: np.ndarray) -> np.ndarray:
    """``|theta|``, the wrapped upright coordinate of each state (``(N, nx)`` or ``(nx,)``).

    Raises ``ValueError`` for a task without an upright coordinate.
    """
    theta = np.asarray(np.asarray(states, dtype=float)[..., _upright_index(task)])
    return np.asarray(np.abs(wrap_angle(theta)))


def upright(task: Task, x: np.ndarray) -> bool:
    """Whether the state ``x`` ``(nx,)`` is upright (module docstring)."""
    return bool(angle_from_upright(task, x) < UPRIGHT_THRESHOLD)


def upright_states(task: Task, states: np.ndarray) -> np.ndarray:
    """Whether each state of ``states`` ``(N, nx)`` is upright: booleans ``(N,)``."""
    return np.asarray(angle_from_upright(task, states) < UPRIGHT_THRESHOLD)


def joint_angles_from_upright(task: Task, states: np.ndarray) -> np.ndarray:
    """``|q_i|`` wrapped, every joint position of joint-space states ``(N, nx)``: ``(N, nx/2)``."""
    q = np.asarray(np.asarray(states, dtype=float)[:, :task.nx // 2])
    return np.asarray(np.abs(wrap_angle(q)))


def joints_upright(task: Task, states: np.ndarray) -> np.ndarray:
    """Whether every joint of each joint-space state is upright (module docstring): ``(N,)``."""
    return np.asarray(np.all(joint_angles_from_upright(task, states) < UPRIGHT_THRESHOLD,
                             axis=1))


def upright_angles(lo: float, hi: float) -> list[float]:
    """The upright values ``2 pi k`` of an upright coordinate within ``[lo, hi]``."""
    turn = 2.0 * math.pi
    return [turn * k for k in range(math.ceil(lo / turn), math.floor(hi / turn) + 1)]


class FirstHeld:
    """The time to upright of a series given one state at a time (module docstring).

    :meth:`add` each state's time and flag in order; :attr:`time` is the answer so far
    (a run still going at the last state counts as lasting to the end).
    """

    def __init__(self, hold_s: float = UPRIGHT_HOLD_S) -> None:
        self.hold_s = hold_s
        self._run_start: float | None = None
        self._found: float | None = None

    def add(self, t: float, ok: bool) -> None:
        """Take the next state: its time and whether it passes."""
        if not ok:
            self._run_start = None
            return
        if self._run_start is None:
            self._run_start = t
        if self._found is None and t - self._run_start >= self.hold_s:
            self._found = self._run_start

    @property
    def time(self) -> float | None:
        """The first time of the first run that held, else of the run at the end, else ``None``."""
        return self._found if self._found is not None else self._run_start


def first_held(t: Iterable[float], ok: Iterable[bool],
               hold_s: float = UPRIGHT_HOLD_S) -> float | None:
    """The time to upright of the flags ``ok`` at times ``t`` (module docstring)."""
    held = FirstHeld(hold_s)
    for ti, oi in zip(t, ok, strict=True):
        held.add(float(ti), bool(oi))
    return held.time


def last_second(t: np.ndarray, hold_s: float = UPRIGHT_HOLD_S) -> np.ndarray:
    """Which times of a non-empty series lie in its last ``hold_s``: ``t >= t[-1] - hold_s``."""
    return np.asarray(t >= t[-1] - hold_s)


def held_to_end(t: np.ndarray, ok: np.ndarray, hold_s: float = UPRIGHT_HOLD_S) -> bool:
    """Whether the flags ``ok`` hold through the last ``hold_s`` of a series spanning as much."""
    if not len(t):
        return False
    return bool(t[-1] - t[0] >= hold_s and np.all(ok[last_second(t, hold_s)]))


def settled_from(t: np.ndarray, ok: np.ndarray) -> float | None:
    """The time of the first state from which ``ok`` holds to the end (``None``: it fails last)."""
    failing = np.flatnonzero(~np.asarray(ok, dtype=bool))
    if failing.size == 0:
        return float(t[0]) if len(t) else None
    first = int(failing[-1]) + 1
    return float(t[first]) if first < len(t) else None


@dataclass(frozen=True)
class Reach:
    """The reach figures of a series (module docstring); times from the first state."""

    reached: bool
    final_error_m: float
    max_error_last_s_m: float
    time_to_target_s: float | None


def position_error(task: Task, states: np.ndarray) -> np.ndarray:
    """The end-effector point's distance (m) from its target, per state ``(N,)``.

    Raises ``ValueError`` for a task without a Cartesian target.
    """
    i = task.target_position_index
    if i is None:
        raise ValueError(f'task {task.name!r} has no Cartesian target (target_position_index)')
    target = task.z_target[i:i + 3]
    return np.asarray(np.linalg.norm(np.asarray(task.phi(states))[:, i:i + 3] - target, axis=1))


def reach(task: Task, t: np.ndarray, states: np.ndarray,
          tolerance: float = REACH_TOLERANCE_M) -> Reach | None:
    """The reach figures of a non-empty series; ``None`` for a task without a target."""
    if task.target_position_index is None:
        return None
    error = position_error(task, states)
    within = error <= tolerance
    settled = settled_from(t, within)
    return Reach(reached=held_to_end(t, within), final_error_m=float(error[-1]),
                 max_error_last_s_m=float(error[last_second(t)].max()),
                 time_to_target_s=None if settled is None else settled - float(t[0]))


def joint_limit_violations(positions: np.ndarray, lower: np.ndarray, upper: np.ndarray
                           ) -> int:
    """How many recorded states ``positions (T, nq)`` are past a position limit.

    A state counts once however many of its joints are past ``lower`` or ``upper``
    (per joint, ``-inf`` and ``inf``: none; the URDF's limits, ``Task.position_limits``).
    """
    q = np.asarray(positions, dtype=float)
    if q.ndim != 2 or q.shape[1] != np.size(lower) or np.shape(lower) != np.shape(upper):
        raise ValueError(f'positions must be (T, {np.size(lower)}) for {np.size(lower)} '
                         f'limits, got shape {q.shape}')
    past = (q < np.asarray(lower, dtype=float)) | (q > np.asarray(upper, dtype=float))
    return int(np.count_nonzero(past.any(axis=1)))


__all__ = ['REACH_TOLERANCE_M', 'UPRIGHT_HOLD_S', 'UPRIGHT_THRESHOLD', 'FirstHeld', 'Reach',
           'angle_from_upright', 'first_held', 'held_to_end', 'joint_angles_from_upright',
           'joint_limit_violations', 'joints_upright', 'last_second', 'position_error',
           'reach', 'settled_from', 'upright', 'upright_angles', 'upright_states', 'wrap_angle']
