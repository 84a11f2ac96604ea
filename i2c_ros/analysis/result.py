"""The result of a bag analysis: the JSON-ready summary and the decimated series for plots.

Built by :class:`i2c_ros.analysis.analyze.Analyzer`, drawn by :mod:`i2c_ros.analysis.plots` and
:mod:`i2c_ros.analysis.report`; :mod:`i2c_ros.analysis.analyze` lists the module that defines
each number.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from i2c_ros.tasks import Task


@dataclass
class Series:
    """Decimated series for plotting (times in log seconds since the bag's first message)."""

    nx: int = 0
    nu: int = 0
    state_names: tuple[str, ...] = ()
    input_names: tuple[str, ...] = ()
    state_units: tuple[str, ...] = ()
    input_units: tuple[str, ...] = ()
    angle_index: int | None = None
    u_min: np.ndarray | None = None
    u_max: np.ndarray | None = None
    state_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    states: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    state_t_plant: np.ndarray = field(default_factory=lambda: np.zeros(0))
    """The plant time (s, :mod:`~i2c_ros.analysis.run_task`) of each of :attr:`states`."""
    command_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    commands: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    sigma_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    sigmas: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    plans: list[tuple[float, np.ndarray]] = field(default_factory=list)
    diag_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    solve_ms: np.ndarray = field(default_factory=lambda: np.zeros(0))
    alpha: np.ndarray = field(default_factory=lambda: np.zeros(0))
    gate_inside: np.ndarray = field(default_factory=lambda: np.zeros(0))
    solve_ms_sample: np.ndarray = field(default_factory=lambda: np.zeros(0))
    cost_per_second: list[tuple[int, float]] = field(default_factory=list)
    round_trip_ms_sample: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def describe(self, task: Task) -> None:
        """Take the task's dimensions, names, limits and units.

        Units where the state is joint positions then velocities: an angle coordinate
        (``Task.angle_indices``) in rad and rad/s with its effort in N m, any other in m
        and m/s with its effort in N; none for other tasks.
        """
        self.nx, self.nu = task.nx, task.nu
        self.state_names = task.state_names or tuple(f'x{i}' for i in range(task.nx))
        self.input_names = tuple(f'u ({j})' for j in task.actuated_joints) or tuple(
            f'u{i}' for i in range(task.nu))
        self.angle_index = task.upright_index
        self.u_min, self.u_max = task.u_min, task.u_max
        joints, angles = list(task.joint_names), set(task.angle_indices)
        if joints and task.nx == 2 * len(joints):
            n = len(joints)
            self.state_units = tuple(('rad' if i % n in angles else 'm')
                                     + ('/s' if i >= n else '') for i in range(task.nx))
            self.input_units = tuple(
                ('N m' if joints.index(j) in angles else 'N') if j in joints else ''
                for j in task.actuated_joints) if len(task.actuated_joints) == task.nu else ()


@dataclass
class Analysis:
    """The result: a JSON-ready :attr:`summary` and the :attr:`series` for the plots."""

    summary: dict[str, Any]
    series: Series
    task: Task | None = field(default=None, repr=False, compare=False)
    """The task the analysis scored the run with (``None``: none known)."""

    def to_json(self, indent: int | None = None) -> str:
        """Return the summary as one JSON object (non-finite numbers become ``null``)."""
        return json.dumps(_finite(self.summary), indent=indent, default=str)


def _finite(value: Any) -> Any:
    """Replace NaN and infinities by ``None`` recursively (JSON has no such numbers)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value


__all__ = ['Analysis', 'Series']
