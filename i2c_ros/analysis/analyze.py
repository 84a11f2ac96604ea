"""Closed-loop analysis of a recorded run, computed in one pass with bounded memory.

:class:`Analyzer` reads the messages of a bag once (:mod:`~i2c_ros.analysis.bag_pass`, in
log-time order) into small tracks, each keeping only running statistics, fixed-size
reservoirs, per-second bins and decimated series for the plots (at most ``max_points``
samples per series; the stride doubles when a series is full, so the kept samples stay
evenly spread over the run), and assembles their parts of the summary.

Times: *log time* is the recorder's receive time of a message; *stamp* is a message's
``header.stamp``. Rates, the duration, latencies and the diagnostics series use log time
(seconds since the first message of the bag). The cost and the time to upright use
*plant time*: state stamps since the first state, scaled by ``dt / period``
(:mod:`~i2c_ros.analysis.run_task`: ``dt`` is the task's step, ``period`` the stamp spacing
of one simulator step, from the recorded ``i2c_ros.simulator_parameters`` ``task_dt`` and
``step_period``; both default to the task's ``dt``, so plant time is stamp time when the
simulator runs in real time).

The summary, part by part, each part's definitions in its module:

- the run: ``bag``, ``task`` (:mod:`~i2c_ros.analysis.run_task`), ``dt_s``,
  ``step_period_s``, ``truncated``;
- the topics and the span of the bag (:mod:`~i2c_ros.analysis.topic_track`);
- the closed-loop cost ``J`` with the held commands (:mod:`~i2c_ros.analysis.cost_track`);
- the time to upright (:mod:`~i2c_ros.analysis.upright_track`, the rule of
  :mod:`i2c_ros.tasks.outcome`);
- the states' count and spacing (:mod:`~i2c_ros.analysis.state_track`);
- the commands and their saturation (:mod:`~i2c_ros.analysis.command_track`);
- the round trip (:mod:`~i2c_ros.analysis.latency_track`);
- the command sigmas (:mod:`~i2c_ros.analysis.covariance_track`);
- the plans (:mod:`~i2c_ros.analysis.plan_track`);
- the planner diagnostics, with the planner's command latency, and the last statuses
  (:mod:`~i2c_ros.analysis.diagnostics`; the names are those of :mod:`i2c_ros.wire.names`);
- the policy path (:mod:`~i2c_ros.analysis.policy_track`);
- the goals, each reached or not, its time to reach and final errors
  (:mod:`~i2c_ros.analysis.goal_track`);
- the joint limits: recorded states past a position limit and the planned probability of
  a violation (:mod:`~i2c_ros.analysis.limit_track`; URDF tasks);
- the plant's engine (``engine``, and ``plant``: its version, timestep, substeps,
  integrator and model hash; ``builtin`` for a bag that does not say) and the recorded
  parameters (:mod:`~i2c_ros.analysis.recorded`), and the warnings.

The result types are in :mod:`~i2c_ros.analysis.result`. Messages are read with
:mod:`i2c_ros.wire.decode` from ``mcap_ros2``'s decoding: no ROS package needed.
"""
from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from typing import Any

from i2c_ros.analysis.bag_pass import BagPass
from i2c_ros.analysis.command_track import CommandTrack
from i2c_ros.analysis.cost_track import CostTrack
from i2c_ros.analysis.covariance_track import CovarianceTrack
from i2c_ros.analysis.diagnostics import DiagnosticsTrack
from i2c_ros.analysis.goal_track import GoalTrack, recorded_tolerances
from i2c_ros.analysis.latency_track import LatencyTrack
from i2c_ros.analysis.limit_track import LimitTrack
from i2c_ros.analysis.plan_track import PlanTrack
from i2c_ros.analysis.policy_track import PolicyTrack
from i2c_ros.analysis.recorded import Metadata, planner_parameters, plant_info, simulator_parameters
from i2c_ros.analysis.result import Analysis, Series
from i2c_ros.analysis.state_track import StateTrack
from i2c_ros.analysis.upright_track import UprightTrack
from i2c_ros.bag.reader import BagMessage, Warn, open_bag


class Analyzer:
    """One-pass analysis of a run: the tracks and the assembly of their summary.

    ``task_name`` (with ``task_args``) forces the task (else the bag's recorded task, else
    the built-in with the joint names of the first state or command, else the planner
    status's ``task`` key); ``dt`` overrides the task's step (else the recorded simulator
    ``task_dt``, else the task's own). ``warn`` takes each warning as it comes.
    """

    def __init__(self, task_name: str | None = None, dt: float | None = None,
                 max_points: int = 4000, max_plans: int = 6, reservoir_size: int = 100_000,
                 warn: Warn | None = None, task_args: str = '') -> None:
        self.cost = CostTrack()
        self.upright = UprightTrack()
        self.states = StateTrack(max_points, reservoir_size)
        self.commands = CommandTrack(max_points)
        self.latency = LatencyTrack(reservoir_size)
        self.covariance = CovarianceTrack(max_points)
        self.plans = PlanTrack(max_plans)
        self.diagnostics = DiagnosticsTrack(max_points, reservoir_size)
        self.policy = PolicyTrack(reservoir_size)
        self.goals = GoalTrack(lambda: recorded_tolerances(self.bag_pass.metadata))
        self.limits = LimitTrack()
        self.bag_pass = BagPass(
            [self.cost, self.upright, self.states, self.commands, self.latency,
             self.covariance, self.plans, self.diagnostics, self.policy, self.goals,
             self.limits],
            warn=warn, task_name=task_name, task_args=task_args, dt=dt)

    def add(self, m: BagMessage) -> None:
        """Take one message (call in log-time order)."""
        self.bag_pass.add(m)

    def set_metadata(self, metadata: Metadata) -> None:
        """Take the bag's metadata records (call before the messages).

        A recorded ``task`` (simulator parameters, else planner parameters) sets the task
        unless ``task_name`` was given.
        """
        self.bag_pass.set_metadata(metadata)

    def finish(self, bag: str = '', truncated: bool = False,
               reader_warnings: Iterable[str] = ()) -> Analysis:
        """Close the last state and return the :class:`Analysis` (call once, at the end)."""
        self.cost.finish()
        self.bag_pass.finish()
        task = self.bag_pass.task
        base = self.bag_pass.run.timebase()
        dt, period = base if base is not None else (None, None)
        metadata = self.bag_pass.metadata
        plant = plant_info(metadata)
        summary: dict[str, Any] = {
            'bag': bag,
            'task': task.name if task is not None else None,
            'dt_s': dt,
            'step_period_s': period,
            'truncated': bool(truncated),
            **self.bag_pass.topics.summary(),
            **self.cost.summary(),
            **self.upright.summary(task),
            **self.states.summary(),
            **self.commands.summary(),
            **self.latency.summary(),
            **self.covariance.summary(),
            **self.plans.summary(),
            **self.diagnostics.summary(),
            **self.policy.summary(),
            **self.goals.summary(self.diagnostics.planner),
            **self.limits.summary(task),
            'engine': plant['engine'],
            'plant': plant,
            'planner_parameters': planner_parameters(metadata) or None,
            'simulator_parameters': simulator_parameters(metadata) or None,
            'warnings': [*reader_warnings, *self.bag_pass.warnings],
        }
        series = Series(cost_per_second=self.cost.bins(),
                        round_trip_ms_sample=self.latency.sample())
        if task is not None:
            series.describe(task)
        self.states.fill(series)
        self.commands.fill(series)
        self.covariance.fill(series)
        self.plans.fill(series)
        self.diagnostics.fill(series)
        return Analysis(summary=summary, series=series, task=task)


def analyze_bag(path: str | os.PathLike[str], task_name: str | None = None,
                dt: float | None = None, warn: Warn | None = None,
                progress: Callable[[int, int], None] | None = None,
                max_points: int = 4000, task_args: str = '') -> Analysis:
    """Read the bag at ``path`` once and analyse it; raises :class:`BagError` on bad input.

    ``task_name`` (with ``task_args``) forces the task: a built-in, a plugin or an import
    path; else the bag's recorded task, else the built-in with the states' joints.
    """
    reader = open_bag(path, on_warning=warn, progress=progress)
    analyzer = Analyzer(task_name=task_name, dt=dt, warn=warn, max_points=max_points,
                        task_args=task_args)
    analyzer.bag_pass.read(reader, path)
    return analyzer.finish(bag=str(path), truncated=reader.truncated,
                           reader_warnings=reader.warnings)


__all__ = ['Analyzer', 'analyze_bag']
