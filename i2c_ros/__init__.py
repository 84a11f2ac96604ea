"""i2c_ros: input inference for control (i2c) as a ROS 2 package.

The public API of the solver core (no ROS imports here)::

    from i2c_ros import I2C, tasks
    sol = I2C(tasks.pendulum(), inference='cubature', mode='expert').solve(iterations=200)

``I2C`` and ``Solution`` load on first use, so ``import i2c_ros.tasks`` stays light.
"""
from __future__ import annotations

from i2c_ros import tasks

__all__ = ['I2C', 'Solution', 'tasks']
__version__ = '0.1.0'


def __getattr__(name: str) -> object:
    if name in ('I2C', 'Solution'):
        from i2c_ros.solver import i2c

        return getattr(i2c, name)
    raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
