"""The pendulum and the cart-pole as MJCF files shipped in the package (``models/*.xml``).

Each file states the built-in task's parameters (method section 7;
:func:`~i2c_ros.tasks.pendulum.pendulum_params`,
:func:`~i2c_ros.tasks.cartpole.cartpole_params`) as bodies, joints and a motor: joint
names are the task's :attr:`~i2c_ros.tasks.task.Task.joint_names`, the motor's control
range its input limits. The task's dynamics are one Euler step of ``dt``; the plant takes
``dt`` in MuJoCo substeps.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

from i2c_ros.engines.mujoco_import import PlantError, first_line, mujoco

MODELS = Path(__file__).resolve().parent / 'models'
TOYS = {'pendulum': MODELS / 'pendulum.xml', 'cartpole': MODELS / 'cartpole.xml'}
"""The shipped MJCF file of each built-in toy task, by task name."""


def mjcf_spec(path: str | Path) -> Any:
    """The ``mujoco.MjSpec`` of an MJCF file; a missing or bad file is one :class:`PlantError`."""
    mj = mujoco()
    if not Path(path).is_file():
        raise PlantError(f'no MJCF file {str(path)!r}')
    try:
        return mj.MjSpec.from_file(str(path))
    except Exception as error:  # noqa: BLE001 - MuJoCo's parser raises several types
        raise PlantError(f'MuJoCo cannot read {Path(path).name}: {first_line(error)}') from None


def toy_spec(name: str) -> Any:
    """The spec of the shipped MJCF of built-in task ``name`` (a key of :data:`TOYS`)."""
    if name not in TOYS:
        raise PlantError(f'no shipped MJCF for task {name!r}; there are {", ".join(TOYS)}')
    return mjcf_spec(TOYS[name])


__all__ = ['MODELS', 'TOYS', 'mjcf_spec', 'toy_spec']
