"""Model agreement: the planner's one-step prediction against the MuJoCo plant.

Before a closed loop on MuJoCo, how far apart are the model the planner plans with
(:attr:`Task.dynamics`, method sections 1 and 7) and the engine? :func:`one_step_error`
draws ``n`` states and inputs uniformly within limits, steps both from each (the plant
without noise) and reports, per state dimension, the median and the 99th percentile of
``|f(x, u) - plant(x, u)|``.

The box: inputs within ``[u_min, u_max]`` (``input_scale < 1``: that fraction of the range
about its middle, for inputs a plan uses rather than every torque the motors can give:
the UR5's wrist takes 28 N m on 0.017 kg m^2, which the planner's step bounds at its
velocity limit); velocities within the joints' velocity limits,
at most ``speed`` (rad/s or m/s, default ``DEFAULT_SPEED``: the limits of the UR5 are
3.15 rad/s, of the double pendulum's model 30); positions within the joints' position
limits and ``[-pi, pi]`` (the dynamics repeat every turn), kept ``dt * speed`` inside a
limit so that no step starts against a joint stop the planner's step does not have.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from i2c_ros.engines.mujoco_import import PlantError
from i2c_ros.engines.mujoco_plant import MujocoPlant
from i2c_ros.tasks.task import Task

Array = np.ndarray
DEFAULT_SPEED = 2.0
PERCENTILE = 99.0


@dataclass(frozen=True)
class Agreement:
    """Per state dimension: the median and 99th percentile of the one-step error."""

    task: str
    state_names: tuple[str, ...]
    median: Array
    p99: Array
    samples: int
    plant: dict[str, object]

    def summary(self) -> dict[str, object]:
        """JSON-ready: the errors by state name, the sample count and the plant's record."""
        return {'task': self.task, 'samples': self.samples, 'plant': self.plant,
                'median': dict(zip(self.state_names, map(float, self.median))),
                'p99': dict(zip(self.state_names, map(float, self.p99)))}


def sample_box(task: Task, speed: float = DEFAULT_SPEED) -> tuple[Array, Array]:
    """``(lower, upper)`` of the state box (module docstring)."""
    n = task.nx // 2
    limits = np.array(task.position_limits, dtype=float) if task.position_limits else \
        np.tile([-np.inf, np.inf], (n, 1))
    v = np.full(n, float(speed))
    if task.velocity_limits:
        v = np.minimum(v, np.asarray(task.velocity_limits, dtype=float))
    margin = task.dt * v
    lower = np.maximum(limits[:, 0] + margin, -np.pi)
    upper = np.minimum(limits[:, 1] - margin, np.pi)
    if np.any(lower >= upper):
        raise PlantError(f'{task.name}: a joint range is narrower than one step at {speed} '
                         f'per second')
    return np.concatenate([lower, -v]), np.concatenate([upper, v])


def one_step_error(task: Task, plant: MujocoPlant, n: int = 1000, seed: int = 0,
                   speed: float = DEFAULT_SPEED, input_scale: float = 1.0) -> Agreement:
    """The planner's one-step error against ``plant`` over ``n`` draws (module docstring)."""
    if not (isinstance(n, int) and n >= 1):
        raise PlantError(f'n must be a positive number of samples, got {n!r}')
    if not (np.isfinite(speed) and speed > 0.0):
        raise PlantError(f'speed must be positive, got {speed!r}')
    if not (np.isfinite(input_scale) and 0.0 < input_scale <= 1.0):
        raise PlantError(f'input_scale must be in (0, 1], got {input_scale!r}')
    rng = np.random.default_rng(seed)
    lower, upper = sample_box(task, speed)
    x = rng.uniform(lower, upper, size=(n, task.nx))
    middle, half = (task.u_max + task.u_min) / 2.0, input_scale * (task.u_max - task.u_min) / 2.0
    u = rng.uniform(middle - half, middle + half, size=(n, task.nu))
    model = np.asarray(task.dynamics(x, u), dtype=float)
    engine = np.array([plant.step(x[i], u[i], noisy=False) for i in range(n)])
    error = np.abs(model - engine)
    names = task.state_names or tuple(f'x{i}' for i in range(task.nx))
    return Agreement(task.name, tuple(names), np.median(error, axis=0),
                     np.percentile(error, PERCENTILE, axis=0), n, plant.info())


__all__ = ['Agreement', 'DEFAULT_SPEED', 'one_step_error', 'sample_box']
