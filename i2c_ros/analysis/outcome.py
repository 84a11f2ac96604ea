"""Whether a recorded run reached its task's goal: upright, or a Cartesian target held.

Computed from the plant's states (times in seconds, any origin) and the task, without
ROS. Upright: ``|theta| < UPRIGHT_THRESHOLD`` (``theta`` the task's ``upright_index``
wrapped to ``(-pi, pi]``) through the last second. Reach: the distance of the task's
end-effector point (``phi(x)`` at ``target_position_index``) from its target, within
``REACH_TOLERANCE_M`` through the last second (``reached``), at the last state
(``final_position_error_m``), and the time from the first state after which it stays
within (``time_to_target_s``, ``None`` if it never settles).
"""
from __future__ import annotations

import numpy as np

from i2c_ros.analysis.analyze import UPRIGHT_HOLD_S as HOLD_S
from i2c_ros.analysis.analyze import UPRIGHT_THRESHOLD, wrap_angle
from i2c_ros.tasks.task import Task

REACH_TOLERANCE_M = 0.01

def _last_second(t: np.ndarray) -> np.ndarray:
    return np.asarray(t >= t[-1] - HOLD_S)


def upright(task: Task, t: np.ndarray, states: np.ndarray) -> dict[str, object]:
    """``{'upright': bool}`` for a swing-up task, ``{}`` otherwise."""
    if task.upright_index is None or states.size == 0:
        return {}
    theta = np.array([wrap_angle(v) for v in states[_last_second(t), task.upright_index]])
    held = bool(t[-1] - t[0] >= HOLD_S and np.all(np.abs(theta) < UPRIGHT_THRESHOLD))
    return {'upright': held}


def reach(task: Task, t: np.ndarray, states: np.ndarray) -> dict[str, object]:
    """``reached``, ``final_position_error_m``, ``time_to_target_s``; ``{}`` without a target."""
    i = task.target_position_index
    if i is None or states.size == 0:
        return {}
    target = task.z_target[i:i + 3]
    error = np.linalg.norm(np.asarray(task.phi(states))[:, i:i + 3] - target, axis=1)
    last = _last_second(t)
    within = error <= REACH_TOLERANCE_M
    outside = np.flatnonzero(~within)
    if outside.size == 0:
        settled: float | None = 0.0
    elif outside[-1] + 1 < t.size:
        settled = float(t[outside[-1] + 1] - t[0])
    else:
        settled = None
    return {
        'reached': bool(t[-1] - t[0] >= HOLD_S and np.all(within[last])),
        'final_position_error_m': float(error[-1]),
        'max_position_error_last_s_m': float(error[last].max()),
        'time_to_target_s': settled,
    }


__all__ = ['REACH_TOLERANCE_M', 'reach', 'upright']
