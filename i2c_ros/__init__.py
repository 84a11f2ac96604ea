"""i2c_ros: input inference for control (i2c) as a ROS 2 package.

The public API of the solver core (no ROS imports here)::

    from i2c_ros import I2C, tasks
    sol = I2C(tasks.pendulum(), inference='cubature', mode='expert').solve(iterations=200)

``I2C``, ``Solution`` and ``tasks`` load on first use: importing one module of the package
(``i2c_ros.tasks``, ``i2c_ros.numerics.jit``) loads only what that module imports, and so
defines no compiled kernel it does not need.
"""
from __future__ import annotations

__all__ = ['I2C', 'Solution', 'tasks']
__version__ = '0.1.0'


def __getattr__(name: str) -> object:
    if name in ('I2C', 'Solution'):
        from i2c_ros.solver import i2c

        return getattr(i2c, name)
    if name == 'tasks':
        import i2c_ros.tasks as tasks

        return tasks
    raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
