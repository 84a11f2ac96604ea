"""The simulator's plant: one step ``x_{t+1}`` from ``x_t`` and the held input, by an engine.

A closed loop (method section 7) needs a plant that the planner meets: a function from the
state and the input to the next state, with the plant noise ``w ~ N(0, S)`` of method
section 8. Two engines answer it behind one :class:`Plant` protocol, so that the node that
steps, publishes and records does not change with the engine:

- ``builtin`` (:class:`BuiltinPlant`): the task's own discrete dynamics ``f(x, u)`` (the
  equations the planner plans with) plus a jump of the state ``L xi``, ``xi ~ N(0, I)``,
  ``L L^T = S``; the mismatch (``mass_scale``, ``damping_scale``) is in the task itself,
  built with those arguments.
- ``mujoco`` (:class:`~i2c_ros.engines.mujoco_plant.MujocoPlant`): the same robot in
  MuJoCo, the noise a generalised force (its module docstring gives the mapping from
  ``S``); the task is the nominal one and the mismatch scales MuJoCo's model.

The choice lives here, ROS-free, rather than in the node: it is a question about the
plant (which engine, which model, which noise), testable without a middleware, and the
node only holds a :class:`Plant`. :func:`make_plant` builds either; an engine that cannot
be built (MuJoCo not installed, a model MuJoCo refuses) is one
:class:`~i2c_ros.engines.mujoco_import.PlantError` line.
"""
from __future__ import annotations

from importlib import metadata
from typing import Protocol

import numpy as np

from i2c_ros.engines.mujoco_import import PlantError
from i2c_ros.tasks.task import Task

Array = np.ndarray
BUILTIN, MUJOCO = 'builtin', 'mujoco'
ENGINES = (BUILTIN, MUJOCO)
"""The engines :func:`make_plant` builds, by the names of the simulator's ``engine``."""


class Plant(Protocol):
    """What a simulator steps: a state update with noise, and what to record about it."""

    note: str
    """A line on what the engine's model leaves out ('' when nothing)."""

    def step(self, x: Array, u: Array, noisy: bool = True) -> Array:
        """The state one task step ``dt`` after ``x`` under input ``u`` (noise if ``noisy``)."""

    def set_process_noise(self, cov: Array) -> None:
        """The plant noise covariance ``S`` from now on (``nx x nx``, the task's state order)."""

    def info(self) -> dict[str, object]:
        """``engine``, ``version``, ``timestep``, ``substeps``, ``integrator``, ``model_sha256``."""


def noise_factor(cov: Array) -> Array | None:
    """``L`` with ``L L^T = cov`` (``cov`` symmetric positive semi-definite), None for zero.

    An isotropic ``s I`` gives ``sqrt(s) I``; otherwise the eigen-decomposition, which,
    unlike a Cholesky factor, also takes a singular ``cov``.
    """
    cov = np.asarray(cov, dtype=float)
    if not np.any(cov):
        return None
    if np.array_equal(cov, cov[0, 0] * np.eye(cov.shape[0])):
        return float(np.sqrt(cov[0, 0])) * np.eye(cov.shape[0])
    lam, vectors = np.linalg.eigh(cov)
    return vectors * np.sqrt(np.clip(lam, 0.0, None))


def package_version() -> str:
    """The installed ``i2c_ros`` distribution's version ('' when it is not installed)."""
    try:
        return metadata.version('i2c_ros')
    except metadata.PackageNotFoundError:
        return ''


class BuiltinPlant:
    """The task's own dynamics plus a Gaussian jump of the state (module docstring)."""

    def __init__(self, task: Task, seed: int = 0) -> None:
        self.task = task
        self.note = ''
        self.rng = np.random.default_rng(seed)
        self.factor = noise_factor(task.process_noise)

    def set_process_noise(self, cov: Array) -> None:
        """The state jump's covariance from now on."""
        self.factor = noise_factor(cov)

    def step(self, x: Array, u: Array, noisy: bool = True) -> Array:
        """``f(x, u) + L xi`` (``f`` clips ``u``, method section 7)."""
        x = self.task.dynamics(x[None, :], u[None, :])[0]
        if noisy and self.factor is not None:
            x = x + self.factor @ self.rng.standard_normal(self.task.nx)
        return x

    def info(self) -> dict[str, object]:
        """The built-in engine (this package's version): the task's step, once per ``dt``."""
        return {'engine': BUILTIN, 'version': package_version(), 'timestep': float(self.task.dt),
                'substeps': 1, 'integrator': 'task', 'model_sha256': ''}


def engine_line(plant: Plant) -> str:
    """``'builtin'`` or ``'mujoco 4.0.0 (5 x 0.002 s, implicitfast)'``: a start-up line's part."""
    info = plant.info()
    if info['engine'] == BUILTIN:
        return BUILTIN
    return (f"{info['engine']} {info['version']} ({info['substeps']} x {info['timestep']:.4g} s, "
            f"{info['integrator']})")


def make_plant(task: Task, engine: str = BUILTIN, *, seed: int = 0,
               timestep: float | None = None, integrator_name: str = 'implicitfast',
               mass_scale: float = 1.0, damping_scale: float = 1.0) -> Plant:
    """The plant of ``task`` on ``engine`` (one of :data:`ENGINES`), noise seeded by ``seed``.

    ``timestep``, ``integrator_name``, ``mass_scale`` and ``damping_scale`` are MuJoCo's
    (:func:`~i2c_ros.engines.mujoco_plant.mujoco_plant`); the built-in engine takes its
    mismatch from the task and refuses scales other than 1 here.
    """
    if engine == MUJOCO:
        from i2c_ros.engines.mujoco_plant import mujoco_plant

        return mujoco_plant(task, timestep=timestep, integrator_name=integrator_name,
                            mass_scale=mass_scale, damping_scale=damping_scale, seed=seed)
    if engine != BUILTIN:
        raise PlantError(f'unknown engine {engine!r}; choose one of {", ".join(ENGINES)}')
    if mass_scale != 1.0 or damping_scale != 1.0:
        raise PlantError('the built-in plant takes mass_scale and damping_scale as task '
                         'arguments (its model is the task)')
    return BuiltinPlant(task, seed)


__all__ = ['BUILTIN', 'ENGINES', 'MUJOCO', 'BuiltinPlant', 'Plant', 'engine_line', 'make_plant',
           'noise_factor', 'package_version']
