"""Live cost weights: a task with new named weights, for the next replan (ROS-free).

The API the planner node calls (and :meth:`RecedingHorizon.set_weights`)::

    apply_weights(task, position_weight=..., orientation_weight=..., joint_weight=...,
                  velocity_weight=..., torque_weight=..., terminal_scale=...) -> Task

Each weight is validated (a finite number >= 0; one :class:`WeightError` line naming it)
and the new ``Q``, ``R`` and ``Qf`` come from
:func:`~i2c_ros.tasks.weights.weight_matrices`, the function the URDF task was built with
(method section 1), so a task given its own weights back is the task. Only the weights
change: targets, features and the compiled model are the task's, so the solver needs no
new code. The named weights are a URDF task's (:attr:`Task.cost_weights`); the other
tasks (pendulum, cartpole, ...) have none and are refused with one line.
"""
from __future__ import annotations

from dataclasses import replace

from i2c_ros.tasks.task import Task
from i2c_ros.tasks.weights import WEIGHT_NAMES, WeightError, weight_matrices

ORIENTATION_ENTRIES = 9


def apply_weights(task: Task, **weights: float) -> Task:
    """``task`` with the given named weights (module docstring); the others kept."""
    current = task.cost_weights
    if current is None:
        raise WeightError(f'task {task.name!r} has no named cost weights '
                          f'({", ".join(WEIGHT_NAMES)} are those of URDF tasks)')
    new = current.updated(weights)
    oriented = task.target_orientation_index is not None
    if not oriented and new.orientation_weight != current.orientation_weight:
        raise WeightError(f'task {task.name!r} has no orientation feature (build it with '
                          'orientation_weight or target_orientation)')
    n = len(task.joint_names)
    n_orientation = ORIENTATION_ENTRIES if oriented else 0
    n_position = task.nphi - 2 * n - n_orientation - task.constraint_features
    Q, R, Qf = weight_matrices(new, n, task.u_max, n_position,
                               n_orientation, task.target_orientation is not None)
    return replace(task, Q=Q, R=R, Qf=Qf, cost_weights=new)


__all__ = ['WeightError', 'apply_weights']
