"""Tasks: the problems i2c solves (method page section 7)."""
from collections.abc import Callable

from i2c_ros.tasks.cartpole import cartpole
from i2c_ros.tasks.linear import linear_covariance, linear_quadratic
from i2c_ros.tasks.model import CompiledModel
from i2c_ros.tasks.pendulum import pendulum
from i2c_ros.tasks.task import CovarianceTarget, Task

BUILTIN: dict[str, Callable[..., Task]] = {
    'pendulum': pendulum, 'cartpole': cartpole, 'linear_covariance': linear_covariance}


def make(name: str, **options: object) -> Task:
    """Build a built-in task by name; unknown names raise ``ValueError``."""
    try:
        factory = BUILTIN[name]
    except KeyError:
        raise ValueError(f"unknown task {name!r}; choose one of {', '.join(BUILTIN)}") from None
    return factory(**options)


__all__ = ['BUILTIN', 'CompiledModel', 'CovarianceTarget', 'Task', 'cartpole',
           'linear_covariance', 'linear_quadratic', 'make', 'pendulum']
