"""The planner parameters whose meaning depends on the task: cost weights, start, effort offset.

Read by the planner node (:mod:`i2c_ros.ros.planner_node`) and its control side
(:mod:`i2c_ros.ros.control`); the parameters themselves are declared in
:data:`i2c_ros.ros.parameters.GOALS`.

- **Live cost weights** (``position_weight``, ... ``terminal_scale``): ``-1``
  (:data:`~i2c_ros.ros.parameters.TASK_WEIGHT`) stands for the weight the task was built
  with; :func:`set_weights` hands a change to
  :meth:`~i2c_ros.planner.receding_horizon.RecedingHorizon.set_weights` (new ``Q``, ``R``,
  ``Qf`` for the next replan, warm-started, no new model code) and returns the reason a
  task refuses it (no named weights, no orientation feature), which the node puts in the
  ``SetParameters`` result.
- **Start output** (:class:`StartOutput`): what a state gets before the first plan of a
  start exists (:mod:`i2c_ros.planner.start`): nothing, the LQR hold of the first state's
  position, or the static gravity torque.
- **Effort offset** (:class:`EffortOffset`): ``gravity`` subtracts the model's gravity
  torque at a state from the effort sent for it, for drivers that add it themselves.
- **The first plan of a start** (:func:`start_plan`): solved from the received state,
  cold (:meth:`~i2c_ros.planner.receding_horizon.RecedingHorizon.first_plan`), or
  warm-started from the warm-up plan where that state lies inside the warm-up plan's gate
  at its first step (the region its posterior covers: a simulator started at ``q0``, not
  an arm started elsewhere), which takes a replan's iterations instead of a cold solve's.

:func:`check_task` refuses at configure what the task cannot give (a weight, the gravity
of a task without a robot model, a hold of a task whose state is not positions then
velocities), one line each.
"""
from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from i2c_ros.planner.receding_horizon import RecedingHorizon, ReplanResult
from i2c_ros.planner.start import StartError, gravity_output, hold_output
from i2c_ros.ros.parameters import TASK_WEIGHT, WEIGHT_HELP
from i2c_ros.solver.policy import Policy
from i2c_ros.tasks import Task
from i2c_ros.tasks.robots.kinematics import Arm, gravity_torque
from i2c_ros.tasks.weights import WeightError

Array = np.ndarray
_NO_ROBOT = "effort_offset gravity: task '{task}' has no robot model (URDF tasks only)"


def weight_changes(changes: Mapping[str, object]) -> dict[str, float]:
    """The cost weights among parameter ``changes`` (name -> value, ``-1`` kept)."""
    return {k: float(v) for k, v in changes.items()  # type: ignore[arg-type]
            if k in WEIGHT_HELP}


def given_weights(values: Mapping[str, object]) -> dict[str, float]:
    """The cost weights that parameter ``values`` set (not ``-1``): those configure applies."""
    return {k: v for k, v in weight_changes(values).items() if v != TASK_WEIGHT}


def resolved(task: Task, weights: Mapping[str, float]) -> dict[str, float]:
    """``weights`` with each ``-1`` replaced by ``task``'s own value (``task``: as built).

    A task without named weights gives only the weights that are not ``-1``.
    """
    own = task.cost_weights
    out = {}
    for name, value in weights.items():
        if value != TASK_WEIGHT:
            out[name] = value
        elif own is not None:
            out[name] = own.values()[name]
    return out


def set_weights(planner: RecedingHorizon, task: Task, weights: Mapping[str, float]
                ) -> str | None:
    """Hand ``weights`` (parameter values) to ``planner`` for its next replan.

    ``task``: the task as built (what ``-1`` stands for). Returns the reason they are
    refused (nothing changes then), or ``None``.
    """
    values = resolved(task, weights)
    if not values:
        return None
    try:
        planner.set_weights(**values)
    except WeightError as error:
        return str(error)
    return None


def start_reason(task: Task, mode: str) -> str | None:
    """Why ``task`` cannot give the start output ``mode``, or ``None``."""
    n = len(task.joint_names)
    if mode == 'gravity' and not isinstance(task.arm, Arm):
        return f'start_output gravity: task {task.name!r} has no robot model (URDF tasks only)'
    if mode == 'hold' and task.nx != 2 * n:
        return (f'start_output hold: task {task.name!r} has no state of positions then '
                f'velocities of its {n} joints')
    return None


def change_reason(task: Task | None, planner: RecedingHorizon | None,
                  changes: Mapping[str, object]) -> str | None:
    """Why the configured ``task`` refuses parameter ``changes``, or ``None``.

    The cost weights among them are handed to ``planner`` (:func:`set_weights`) when the
    rest is accepted. Unconfigured (``task`` ``None``): nothing to check here, as
    :func:`check_task` checks them at configure.
    """
    if task is None or planner is None:
        return None
    mode = changes.get('start_output')
    reason = None if mode is None else start_reason(task, str(mode))
    if changes.get('effort_offset') == 'gravity' and not isinstance(task.arm, Arm):
        reason = reason or _NO_ROBOT.format(task=task.name)
    return reason or set_weights(planner, task, weight_changes(changes))


def check_task(task: Task, values: Mapping[str, object]) -> None:
    """Raise ``ValueError`` (one line) for a parameter value ``task`` cannot take."""
    given = given_weights(values)
    if given and task.cost_weights is None:
        raise ValueError(f'{", ".join(sorted(given))} given, but task {task.name!r} has no '
                         'named cost weights (URDF tasks have them)')
    reason = start_reason(task, str(values['start_output']))
    if reason:
        raise ValueError(reason)
    if values['effort_offset'] == 'gravity' and not isinstance(task.arm, Arm):
        raise ValueError(_NO_ROBOT.format(task=task.name))


def start_plan(planner: RecedingHorizon, x: Array, stamp_ns: int) -> ReplanResult:
    """The first plan of a start from the received state ``x`` (module docstring).

    Raises :class:`~i2c_ros.solver.constants.SolverError` as the solves do.
    """
    plan = planner.plan
    if plan is not None and plan.origin_ns is None and plan.act(x, 0).inside:
        return planner.replan(x, stamp_ns)  # inside the warm-up plan's gate: warm
    return planner.first_plan(x, stamp_ns)


class EffortOffset:
    """What is subtracted from an effort sent for a state: zero, or its gravity torque."""

    def __init__(self, task: Task, mode: str) -> None:
        self.task = task
        self.gravity = mode == 'gravity'
        self._n = len(task.joint_names)

    def __call__(self, x: Array) -> Array | float:
        """The offset ``(nu,)`` at state ``x`` (``0.0`` for ``none``): not clipped."""
        if not self.gravity:
            return 0.0
        return gravity_torque(self.task, np.asarray(x, dtype=float)[:self._n])


class StartOutput:
    """The start output of one start (module docstring); :meth:`reset` begins the next.

    The hold's feedback is computed once, at the first state of the start (a Riccati
    solve: milliseconds for an arm), and answers every state after it.
    """

    def __init__(self, task: Task) -> None:
        self.task = task
        self._hold: Policy | None = None

    def reset(self) -> None:
        """Forget the held state: the next start holds its own first state."""
        self._hold = None

    def prepare(self, mode: str) -> None:
        """Compute a hold once at the task's ``x0`` (``mode`` hold), off the first state.

        The first hold of a process builds the linearisation's code (tens of ms); this
        moves that cost to configure.
        """
        if mode == 'hold':
            hold_output(self.task, self.task.x0)

    def __call__(self, mode: str, x: Array) -> Array | None:
        """The effort for state ``x`` under ``mode`` (``None``: no command).

        Raises ``ValueError`` (:class:`~i2c_ros.planner.start.StartError`) or
        ``numpy.linalg.LinAlgError`` for an output the task cannot give at ``x``.
        """
        if mode == 'gravity':
            return gravity_output(self.task, x)
        if mode != 'hold':
            return None
        if self._hold is None:
            self._hold = hold_output(self.task, x)
        return self._hold.act(0, x).u


__all__ = ['EffortOffset', 'StartError', 'StartOutput', 'change_reason', 'check_task',
           'given_weights', 'resolved', 'set_weights', 'start_plan', 'start_reason',
           'weight_changes']
