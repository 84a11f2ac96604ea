"""What the bag pass (:mod:`.bag_pass`) hands its tracks: decoded records, the Track interface.

Times: *log time* (``log_ns``) is the recorder's receive time, ``t`` the log time in
seconds since the bag's first message, a *stamp* a message's ``header.stamp`` (0 for a
command without a header). A track overrides the :class:`Track` methods of the records it
wants; each record is decoded once, by the pass, for every track.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from i2c_ros.bag.reader import BagMessage
from i2c_ros.planner.goals import Goal
from i2c_ros.tasks import Task
from i2c_ros.wire import names
from i2c_ros.wire.decode import plan_states_from_msg, stamp_to_ns


@dataclass(frozen=True)
class State:
    """A decoded state: times, the state vector and its plant time (:mod:`.run_task`)."""

    log_ns: int
    t: float
    stamp_ns: int
    x: np.ndarray
    task: Task
    t_plant: float
    period: float
    """The stamp spacing of one plant step (s)."""


@dataclass(frozen=True)
class Command:
    """A command: times, its input ``u`` (the task's actuated-joint order) and the task."""

    log_ns: int
    t: float
    stamp_ns: int
    u: np.ndarray
    task: Task


@dataclass(frozen=True)
class Plan:
    """A plan message, decoded on demand (its points are the costly part)."""

    message: BagMessage
    t: float
    task: Task | None

    def stamp_ns(self) -> int:
        """The plan's ``header.stamp``: the stamp of the state it was solved from."""
        return stamp_to_ns(self.message.message.header.stamp)

    def states(self) -> np.ndarray:
        """The planned states ``(points, nx)``; needs the task."""
        if self.task is None:
            raise ValueError('a plan needs the task to be read')
        return plan_states_from_msg(self.task, self.message.message)


@dataclass(frozen=True)
class Status:
    """One ``DiagnosticStatus`` as recorded: name, level, values and ``t``, its log time in s.

    ``t`` is the log time itself (``log_ns * 1e-9``), not from the bag's first message.
    """

    t: float
    name: str
    level: int
    values: dict[str, str]


class Track:
    """A consumer of the pass (module docstring): each method does nothing unless overridden."""

    def on_message(self, m: BagMessage, role: str) -> None:
        """Every message, read or not, before it is decoded."""

    def on_state(self, s: State) -> None:
        """A decoded state."""

    def on_command(self, c: Command) -> None:
        """A command that passed its checks."""

    def on_rejected_command(self, c: Command) -> None:
        """A command that failed its checks: ``u`` the efforts as recorded."""

    def on_covariance(self, t: float, cov: np.ndarray) -> None:
        """A command covariance matrix logged ``t`` s into the bag."""

    def on_plan(self, p: Plan) -> None:
        """A plan message."""

    def on_statuses(self, t: float, statuses: Sequence[Status]) -> None:
        """The statuses of one ``DiagnosticArray`` logged ``t`` s into the bag."""

    def on_policy(self, log_ns: int, start_ns: int) -> None:
        """A ``policy`` message (:mod:`.policy_track`): its log time and start stamp."""

    def on_applied(self, log_ns: int, u: np.ndarray) -> None:
        """The simulator's applied input (:mod:`.policy_track`)."""

    def on_goal(self, t: float, goal: Goal | None) -> None:
        """A goal logged ``t`` s into the bag (:mod:`.goal_track`); ``None``: no goal."""


def is_planner_status(name: str) -> bool:
    """Whether a status name is the planner's (``i2c_planner``, maybe with a prefix)."""
    return name == names.PLANNER_STATUS or name.endswith(names.PLANNER_STATUS)


def is_executor_status(name: str) -> bool:
    """Whether a status name is the executor node's (``i2c_executor``, or ending in it)."""
    return name == names.EXECUTOR_STATUS or name.endswith(names.EXECUTOR_STATUS)


def is_simulator_status(name: str) -> bool:
    """Whether a status name is the simulator's (``simulator`` or ``<node>: simulator``)."""
    return name == names.SIMULATOR_STATUS or name.endswith(': ' + names.SIMULATOR_STATUS)


__all__ = ['Command', 'Plan', 'State', 'Status', 'Track', 'is_executor_status',
           'is_planner_status', 'is_simulator_status']
