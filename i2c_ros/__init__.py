"""i2c_ros: input inference for control (i2c) as a ROS 2 package.

The public API of the solver core (no ROS imports here)::

    from i2c_ros import I2C, tasks
    sol = I2C(tasks.pendulum(), inference='cubature', mode='expert').solve(iterations=200)
"""
from i2c_ros import tasks
from i2c_ros.solver.i2c import I2C, Solution

__all__ = ['I2C', 'Solution', 'tasks']
__version__ = '0.1.0'
