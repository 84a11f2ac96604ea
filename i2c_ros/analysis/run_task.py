"""The task of a recorded run and its time base, found as the bag is read.

The task: the one named by the user (``task_name``), else the bag's recorded task
(simulator parameters, else planner parameters; a name that is an import path is never
made from the file, :func:`~i2c_ros.analysis.recorded.named_safely`), else the built-in
whose joints are those of the first state or command, else the planner status's ``task``.

The time base ``(dt, period)``: ``dt`` the task's step (the ``dt`` argument, else the
recorded simulator parameter ``task_dt``, else the task's own) and ``period`` the stamp
spacing of one plant step (the recorded ``step_period``, else ``dt``): the simulator steps
every ``dt / time_scale`` when it is not in real time. *Plant time* is a state's stamp
since the first state, scaled by ``dt / period``.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Iterable

from i2c_ros import tasks
from i2c_ros.analysis.recorded import (
    Metadata,
    TaskFinder,
    named_safely,
    parse_positive,
    planner_parameters,
    simulator_parameters,
)
from i2c_ros.tasks import Task
from i2c_ros.wire import names


class RunTask:
    """The run's task and time base (module docstring); ``warn`` takes each warning."""

    def __init__(self, warn: Callable[[str], None], task_name: str | None = None,
                 task_args: str = '', dt: float | None = None) -> None:
        self._finder = TaskFinder()
        self.task: Task | None = self._finder.get(task_name, task_args) if task_name else None
        if dt is not None and not (dt > 0 and math.isfinite(dt)):
            raise ValueError(f'dt must be a positive number, got {dt!r}')
        self._dt = dt
        self._warn = warn
        self._warned = False
        self._recorded: str | None = None
        self._simulator: dict[str, object] = {}
        self._timebase: tuple[float, float] | None = None
        self._first_stamp: int | None = None

    def use_metadata(self, metadata: Metadata) -> None:
        """Take the bag's metadata records: the recorded task (unless one is set) and timing."""
        self._simulator = simulator_parameters(metadata)
        self._timebase = None
        if self.task is not None:
            return
        for record in (self._simulator, planner_parameters(metadata)):
            name = record.get(names.TASK)
            if isinstance(name, str) and name:
                if not named_safely(name) and self._recorded != name:
                    self._warn(f'task {name!r} of the bag is an import path: not imported')
                self._recorded = name
                self.task = self._finder.find(name, record.get('task_args', ''))
                if self.task is not None:
                    break

    def by_joints(self, joints: Iterable[str], actuated: bool) -> Task | None:
        """The task, found from a message's (actuated) joint names while none is known.

        Warns once when no built-in has those joints.
        """
        if self.task is None:
            self.task = self._finder.by_joints(joints, actuated)
            if self.task is None and not self._warned:
                self._warned = True
                recorded = (f'the recorded task {self._recorded!r} cannot be made here '
                            '(is its module on PYTHONPATH?) and ') if self._recorded else ''
                self._warn(f'{recorded}no built-in task has the joints '
                           f'{sorted(set(joints))}; pass --task for the cost and command '
                           'statistics')
        return self.task

    def by_planner(self, name: str | None) -> None:
        """The task, from the built-in the planner's status names, while none is known."""
        if self.task is None and name in tasks.BUILTIN:
            self.task = self._finder.get(name)

    def timebase(self) -> tuple[float, float] | None:
        """``(dt, period)`` (module docstring); ``None`` while the task is unknown."""
        if self._timebase is not None:
            return self._timebase
        if self.task is None:
            return None
        dt = self._dt or parse_positive(self._simulator.get(names.TASK_DT)) or self.task.dt
        period = parse_positive(self._simulator.get(names.STEP_PERIOD)) or dt
        self._timebase = (dt, period)
        return self._timebase

    def plant_time(self, task: Task, stamp_ns: int) -> tuple[float, float]:
        """A state's plant time (s since the first state's stamp) and the step ``period``."""
        if self._first_stamp is None:
            self._first_stamp = stamp_ns
        dt, period = self.timebase() or (task.dt, task.dt)
        return (stamp_ns - self._first_stamp) / 1e9 * dt / period, period


__all__ = ['RunTask']
