"""What ``i2c-ros demo`` starts both nodes with: a parameter file, or defaults for a URDF task.

The parameter file is ``--config``, else the shipped ``config/<task>.yaml``. A task built
from a URDF (:func:`~i2c_ros.tasks.robots.urdf.urdf_task`, which records its joints' kinds:
``--task urdf``, a plugin calling it) without either gets defaults for URDF tasks
(:func:`choose_setup`, :func:`urdf_defaults`): the planner and simulator settings of the
shipped UR5 reach (``config/ur5_reach.yaml``: EM iterations per replan and to warm up,
trigger, process noise, command timeout) with ``inference: linearize`` (exact Jacobians of
the robot, the UR5's choice); as the horizon, the UR5's look-ahead in seconds in the task's
steps (unless ``--task-args`` sets one); as the replan rate, the UR5's, lowered where the
model cannot sustain it: to the whole number of Hz at which a warm replan, timed on this
machine before the nodes start (:func:`replan_ms`: the planner's receding-horizon replans
without ROS), takes at most half the period (:func:`sustainable_rate`; the node adds its
messages, and the simulator and DDS share the cores). One line on stderr states them and
the summary records them (``config_defaults``); ``--param`` overrides any. Another task
without a parameter file is refused, except a plugin's, which runs on the nodes' defaults.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from i2c_ros.commands import CommandError
from i2c_ros.ros import bringup
from i2c_ros.ros.share import config_path, shipped_tasks
from i2c_ros.wire import names

if TYPE_CHECKING:
    from i2c_ros.tasks import Task

Measure = Callable[['Task', Mapping[str, Any]], float]
"""How long a warm replan of a task with some planner parameters takes, in ms."""
URDF_BASE = 'ur5_reach'
"""The shipped config whose settings a URDF task without a parameter file gets."""
URDF_INFERENCE = 'linearize'
"""The inference of the defaults: the exact Jacobians of the robot, as the UR5's config."""
REPLAN_SHARE = 0.5
"""The share of a replan period that the replan may take (:func:`sustainable_rate`)."""
TIMED_REPLANS = 5
"""Warm replans timed by :func:`replan_ms` (their median)."""
TIMED_WARMUP = 10
"""EM iterations of the cold solve before them (the plan they start from; not timed)."""


@dataclass(frozen=True)
class Setup:
    """What both nodes start with: a parameter file, or defaults (module docstring)."""

    config: Path | None
    defaults: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    """Parameters by node name (``--param`` texts before the user's), for a URDF task."""
    text: str = ''
    """The defaults in words."""
    replan_ms: float | None = None

    def note(self, spec: str) -> str:
        """The one line that states the defaults (``''`` without)."""
        return f'demo: no config for {spec!r}; URDF defaults: {self.text}' if self.text else ''

    def params(self) -> list[str]:
        """The defaults as ``NODE:NAME:=VALUE`` texts."""
        return [f'{node}:{name}:={bringup.ros_value(name, value)}'
                for node, values in self.defaults.items() for name, value in values.items()]

    def record(self) -> dict[str, Any]:
        """``config`` and, with defaults, ``config_defaults`` for the summary."""
        out: dict[str, Any] = {'config': str(self.config) if self.config else None}
        if self.defaults:
            out['config_defaults'] = {'text': self.text, 'from': str(config_path(URDF_BASE)),
                                      'replan_ms': self.replan_ms,
                                      **{node: dict(v) for node, v in self.defaults.items()}}
        return out


def is_urdf_task(task: Task) -> bool:
    """Whether ``task`` was built from a URDF (``urdf_task`` records its joints' kinds)."""
    return bool(task.joint_kinds)


def choose_setup(spec: str, task: Task, config: str | None = None, task_args: str = '',
                 measure: Measure | None = None) -> Setup:
    """The parameter file or the defaults the demo of ``spec`` runs with (module docstring).

    ``measure(task, planner)`` gives the ms of a warm replan with the planner parameters
    ``planner`` (:func:`replan_ms`). A built-in task that is not a URDF task and has no
    parameter file is a :class:`CommandError`.
    """
    from i2c_ros import tasks

    if config:
        return Setup(Path(config))
    if spec in shipped_tasks():
        return Setup(config_path(spec))
    if is_urdf_task(task):
        return urdf_defaults(task, task_args, measure or replan_ms)
    if spec in tasks.BUILTIN:
        raise CommandError(f'no shipped config for task {spec!r}, which is not a URDF task; '
                           'pass --config with a parameter file of planner_node and '
                           'simulator_node')
    return Setup(None)


def urdf_defaults(task: Task, task_args: str, measure: Measure) -> Setup:
    """The defaults for a URDF task without a parameter file (module docstring)."""
    from i2c_ros import tasks
    from i2c_ros.tasks.robots.shipped import UR5_WEIGHTS

    base = bringup.read_parameters(config_path(URDF_BASE))
    planner = {k: v for k, v in base[names.PLANNER_NODE].items() if k != names.TASK}
    simulator = {k: v for k, v in base[names.SIMULATOR_NODE].items()
                 if k not in (names.TASK, 'wait_for_planner')}
    planner['inference'] = URDF_INFERENCE
    if 'horizon' in tasks.parse_task_args(task_args or None):
        planner.pop('horizon', None)
    else:
        look_ahead = float(planner.get('horizon', UR5_WEIGHTS['horizon'])) * UR5_WEIGHTS['dt']
        planner['horizon'] = max(1, round(look_ahead / task.dt))
    ms = measure(task, planner)
    planner['replan_rate'] = sustainable_rate(ms, float(planner['replan_rate']))
    text = (f"inference {URDF_INFERENCE}, replan {planner['replan_rate']:g} Hz (a warm replan "
            f"of {planner.get('iterations_per_replan')} EM iterations measured at {ms:.2g} ms), "
            f"horizon {planner.get('horizon', task.horizon)}, warm-up "
            f"{planner.get('warmup_iterations')} iterations, the other settings of "
            f"config/{URDF_BASE}.yaml; --config or --param to change them")
    return Setup(None, {names.PLANNER_NODE: planner, names.SIMULATOR_NODE: simulator}, text,
                 ms)


def sustainable_rate(replan_ms: float, ceiling: float) -> float:
    """The replan rate in whole Hz within ``[1, ceiling]`` that replans of ``replan_ms`` sustain.

    A replan takes at most :data:`REPLAN_SHARE` of the period.
    """
    budget = REPLAN_SHARE * 1e3 / max(replan_ms, 1e-3)
    return float(max(1, min(math.floor(ceiling), math.floor(budget))))


def replan_ms(task: Task, planner: Mapping[str, Any]) -> float:
    """The median ms of :data:`TIMED_REPLANS` warm replans of ``task`` from its ``x0``.

    By the receding-horizon planner the node runs, with the options among the planner
    parameters ``planner``, after a cold solve of :data:`TIMED_WARMUP` iterations (which also
    compiles the kernels, cached on disk where the node finds them). A task the solver
    cannot solve raises :class:`~i2c_ros.solver.constants.SolverError`.
    """
    from i2c_ros.planner.receding_horizon import RecedingHorizon
    from i2c_ros.solver.options import PlannerOptions

    options = PlannerOptions().updated(
        {**planner, 'warmup_iterations': TIMED_WARMUP, 'schedule': 'expert'},
        ignore_unknown=True)
    receding = RecedingHorizon(task, options)
    receding.warm_up()
    receding.adopt_origin(0)
    step_ns = round(task.dt * 1e9)
    times = [receding.replan(task.x0, k * step_ns).solve_ms for k in range(1, TIMED_REPLANS + 1)]
    return float(sorted(times)[len(times) // 2])


__all__ = ['REPLAN_SHARE', 'Setup', 'URDF_BASE', 'choose_setup', 'is_urdf_task', 'replan_ms',
           'sustainable_rate', 'urdf_defaults']

