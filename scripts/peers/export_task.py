"""Write a URDF reach task's numbers to JSON, for a peer solver in its own environment.

Run with the package's environment; the peer (scripts/peers/crocoddyl_ur5.py, crocoddyl on
pin 3.8.0) reads the file and imports nothing of i2c_ros::

    PYTHONPATH=. .venv/bin/python scripts/peers/export_task.py ur5_reach > task.json
    PYTHONPATH=. .venv/bin/python scripts/peers/export_task.py ur5_reach '{"v_max": 1e9}'

The JSON holds what the cost ``J`` of method section 1 and the step of method section 7
need: the URDF's path, the frame and its point, ``dt``, ``H``, ``x0``, the targets
``z*`` (running, ``[q*; v*; p*; u*]``) and ``zT*`` (terminal), the diagonals of ``Q``,
``R`` and ``Qf``, the input limits, the velocity bound of the step, armature, damping,
friction and gravity, the initial inputs (the task's ``input_prior_mean``, clipped, as the
project's iLQR starts from) and three checks the peer compares its own model with: the
tool point at ``q0``, the gravity torque at ``q*`` and one step ``f(x0, u0)``.
"""
from __future__ import annotations

import json
import os
import sys
from typing import Any

import numpy as np

from i2c_ros import tasks
from i2c_ros.tasks.task import Task


def urdf_path(robot: str) -> str:
    """The file of example-robot-data's ``robot`` (the one the project's loader reads)."""
    from example_robot_data.robots_loader import (  # type: ignore[import-untyped]
        ROBOTS,
        getModelPath,
    )

    loader = ROBOTS[robot]
    relative = os.path.join(loader.path, loader.urdf_subpath, loader.urdf_filename)
    return os.path.realpath(os.path.join(getModelPath(relative), relative))


def _diagonal(name: str, matrix: np.ndarray) -> list[float]:
    """The diagonal of a weight matrix that has nothing off it (the URDF tasks' form)."""
    off = matrix - np.diag(np.diag(matrix))
    if np.any(off != 0.0):
        raise ValueError(f'{name} is not diagonal; the peer takes diagonal weights only')
    return [float(v) for v in np.diag(matrix)]


def layout(task: Task) -> int:
    """``n`` (joints) after checking the features are ``[q; v; p]`` or ``[q; v; p; c]``.

    ``c``: the ``2 n`` joint-limit features (:mod:`i2c_ros.tasks.robots.joint_limits`),
    where the task has them; no orientation feature.
    """
    n = task.nx // 2
    extra = 0 if task.joint_limits is None else 2 * n
    if task.nphi != 2 * n + 3 + extra or task.target_position_index != 2 * n:
        raise ValueError(f'{task.name}: the peer takes features [q; v; p] and the joint-limit '
                         f'ones, got {task.nphi} with the point at '
                         f'{task.target_position_index}')
    if task.nu != n:
        raise ValueError(f'{task.name}: the peer takes one actuated input per joint')
    return n


def model_numbers(task: Task) -> dict[str, Any]:
    """The step's physical numbers (the robot as the task's model has it)."""
    robot = task.arm.robot
    n = layout(task)
    params = task.compiled.params if task.compiled is not None else None
    v_max = [float(v) for v in task.velocity_limits] if task.velocity_limits else [np.inf] * n
    return {'gravity': [float(g) for g in robot.gravity],
            'armature': [float(a) for a in robot.armature],
            'damping': [float(d) for d in robot.damping],
            'friction': [float(f) for f in robot.friction],
            'v_max': v_max, 'implicit_damping': bool(params is not None and params[5] == 1.0)}


def limit_bounds(task: Task) -> dict[str, list[float]] | None:
    """The joint-limit features' bounds ``b_lo``, ``b_up``, ``b_v`` (``None``: no features)."""
    if task.joint_limits is None:
        return None
    lower, upper, speed = task.joint_limits.bounds()
    return {'lower': [float(v) for v in lower], 'upper': [float(v) for v in upper],
            'speed': [float(v) for v in speed]}


def cost_check(task: Task, seed: int = 0) -> dict[str, Any]:
    """A trajectory past every bound (speeds to 3 ``v_max``, inputs to 1.5 ``u_max``) and its ``J``.

    The peer's cost of the same ``xs``, ``us`` (whatever its dynamics) must equal it.
    """
    rng = np.random.default_rng(seed)
    n, H = task.nx // 2, task.horizon
    speed = np.minimum(np.asarray(task.velocity_limits or [3.0] * n, dtype=float), 5.0)
    xs = np.tile(np.asarray(task.x0, dtype=float), (H + 1, 1))
    xs[:, :n] += rng.uniform(-1.0, 1.0, (H + 1, n))
    xs[:, n:] = rng.uniform(-3.0, 3.0, (H + 1, n)) * speed
    us = rng.uniform(-1.5, 1.5, (H, task.nu)) * task.u_max
    return {'xs': xs.tolist(), 'us': us.tolist(), 'cost': float(task.cost(xs, us))}


def export(task: Task, robot: str, task_args: dict[str, Any]) -> dict[str, Any]:
    """The JSON of the module docstring for ``task``, built from ``robot``'s URDF."""
    n = layout(task)
    us0 = task.clip(np.asarray(task.input_prior_mean, dtype=float))
    x0 = np.asarray(task.x0, dtype=float)
    point = task.phi(x0[None])[0, 2 * n:2 * n + 3]
    step = task.dynamics(x0[None], us0[:1])[0]
    return {
        'task': task.name, 'task_args': task_args, 'urdf': urdf_path(robot),
        'frame': task.arm.frame, 'frame_offset': [float(v) for v in task.arm.offset],
        'joint_names': list(task.joint_names), 'dt': float(task.dt),
        'horizon': int(task.horizon), 'x0': x0.tolist(),
        'z_target': [float(v) for v in task.z_target],
        'zT_target': [float(v) for v in task.zT_target],
        'Q': _diagonal('Q', task.Q), 'R': _diagonal('R', task.R),
        'Qf': _diagonal('Qf', task.Qf),
        'u_min': [float(v) for v in task.u_min], 'u_max': [float(v) for v in task.u_max],
        'us0': us0.tolist(), 'process_noise': float(task.process_noise[0, 0]),
        **model_numbers(task), 'limits': limit_bounds(task),
        'check': {'cost': cost_check(task), 'point_at_x0': point.tolist(),
                  'gravity_at_goal': task.z_target[-n:].tolist(), 'step_x0_u0': step.tolist()}}


def main(argv: list[str]) -> int:
    """``export_task.py TASK [TASK_ARGS_JSON]``: the JSON on stdout."""
    name = argv[0] if argv else 'ur5_reach'
    task_args = json.loads(argv[1]) if len(argv) > 1 else {}
    task = tasks.make(name, task_args)
    robot = {'ur5_reach': 'ur5'}.get(name, task_args.get('robot', name))
    print(json.dumps(export(task, robot, task_args), indent=1))
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
