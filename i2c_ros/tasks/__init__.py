"""Tasks: the problems i2c solves (method section 7).

Built-ins (:mod:`.pendulum`, :mod:`.cartpole`, :mod:`.linear`), the compiled-model
contract (:mod:`.model`), validation (:mod:`.validation`) and tasks by name or import path
(:mod:`.registry`, :func:`make`).
"""
from i2c_ros.tasks.cartpole import cartpole
from i2c_ros.tasks.linear import linear_covariance, linear_quadratic
from i2c_ros.tasks.model import CompiledModel
from i2c_ros.tasks.pendulum import pendulum
from i2c_ros.tasks.registry import BUILTIN, make, parse_task_args, resolve
from i2c_ros.tasks.task import CovarianceTarget, Task
from i2c_ros.tasks.validation import TaskError, validate_task

__all__ = ['BUILTIN', 'CompiledModel', 'CovarianceTarget', 'Task', 'TaskError', 'cartpole',
           'linear_covariance', 'linear_quadratic', 'make', 'parse_task_args', 'pendulum',
           'resolve', 'validate_task']
