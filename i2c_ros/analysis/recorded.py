"""What a bag records about its run as text: parameter records, status values and the task.

The nodes write parameters as JSON texts into the metadata records of
:mod:`i2c_ros.wire.names` and status values as strings into ``/diagnostics``; this module reads
them back (numbers that do not parse, or are not finite, become ``None``) and finds the
built-in task of a run from its joint names.
"""
from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping
from typing import Any

from i2c_ros import tasks
from i2c_ros.tasks import Task
from i2c_ros.wire.names import PLANNER_PARAMETERS, PLANT, SIMULATOR_PARAMETERS

Metadata = Mapping[str, Mapping[str, str]]
"""A bag's metadata records: record name -> (key -> text)."""


def parse_value(text: str) -> Any:
    """Parse a recorded parameter value (JSON text, else YAML); keep the text if both fail.

    The nodes record JSON. YAML (PyYAML, which comes with the ROS requirements) reads the
    plain scalars other writers use; without PyYAML such a value stays text.
    """
    try:
        return json.loads(text)
    except ValueError:
        pass
    try:
        import yaml
    except ImportError:
        return text
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError:
        return text


def planner_parameters(metadata: Metadata) -> dict[str, Any]:
    """Return the recorded planner parameters (name -> parsed value) of a bag's metadata."""
    return {k: parse_value(v) for k, v in metadata.get(PLANNER_PARAMETERS, {}).items()}


def simulator_parameters(metadata: Metadata) -> dict[str, Any]:
    """Return the recorded simulator parameters (name -> parsed value) of a bag's metadata."""
    return {k: parse_value(v) for k, v in metadata.get(SIMULATOR_PARAMETERS, {}).items()}


BUILTIN_PLANT = {'engine': 'builtin'}
"""The plant of a bag that does not say: the simulator's own dynamics."""


def plant_info(metadata: Metadata) -> dict[str, Any]:
    """The recorded plant (engine, version, timestep, substeps, integrator, model hash).

    From the simulator's parameter record (its ``plant``); a bag without one ran the
    built-in engine (:data:`BUILTIN_PLANT`).
    """
    plant = simulator_parameters(metadata).get(PLANT)
    return dict(plant) if isinstance(plant, dict) and plant.get('engine') else \
        dict(BUILTIN_PLANT)


def parse_float(text: Any) -> float | None:
    """Return ``text`` as a finite float, else ``None``."""
    try:
        v = float(text)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def parse_positive(value: Any) -> float | None:
    """Return ``value`` as a finite float above zero, else ``None``."""
    v = parse_float(value)
    return v if v is not None and v > 0 else None


def parse_int(text: Any) -> int | None:
    """Return ``text`` as a finite number truncated to an int, else ``None``."""
    v = parse_float(text)
    return None if v is None else int(v)


class TaskFinder:
    """Make tasks by name (each once) and find built-ins by joint names."""

    def __init__(self) -> None:
        self._cache: dict[tuple[str, str], Task] = {}

    def get(self, name: str, task_args: str = '') -> Task:
        """Return the task ``name`` with ``task_args`` (made on first use)."""
        key = (name, task_args or '')
        if key not in self._cache:
            self._cache[key] = tasks.make(name, task_args or None)
        return self._cache[key]

    def find(self, name: str, task_args: object = '') -> Task | None:
        """The recorded task of a run, or ``None`` where it cannot be made here.

        A plugin task whose module is not importable where the bag is analysed, say, or a
        task named by an import path (:func:`named_safely`).
        """
        if not named_safely(name):
            return None
        try:
            return self.get(name, task_args if isinstance(task_args, str) else '')
        except tasks.TaskError:
            return None

    def by_joints(self, names: Iterable[str], actuated: bool) -> Task | None:
        """Return the built-in task whose (actuated) joints are exactly ``names``, else ``None``."""
        wanted = set(names)
        if not wanted:
            return None
        for name in ('pendulum', 'cartpole', *tasks.BUILTIN):
            task = self.get(name)
            joints = task.actuated_joints if actuated else task.joint_names
            if set(joints) == wanted:
                return task
        return None


def named_safely(name: str) -> bool:
    """Whether a task named in a file (a bag's record) may be made: not an import path.

    A built-in or an installed plugin (code the user installed) may; ``package.module:factory``
    would import and call whatever the file names, so a bag's task given that way is made
    only when the user names it (``--task``), never from the file alone.
    """
    return ':' not in name


_FINDER = TaskFinder()


def task_for_joints(names: Iterable[str], actuated: bool) -> Task | None:
    """Return the built-in task whose (actuated) joints are exactly ``names``, else ``None``."""
    return _FINDER.by_joints(names, actuated)


__all__ = ['BUILTIN_PLANT', 'Metadata', 'TaskFinder', 'named_safely', 'parse_float', 'parse_int',
           'parse_positive', 'parse_value', 'planner_parameters', 'plant_info',
           'simulator_parameters', 'task_for_joints']
