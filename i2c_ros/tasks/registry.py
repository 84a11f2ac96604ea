"""Tasks by name: the built-ins, installed plugins and import paths ``package.module:factory``.

Wherever a task is named (the nodes' ``task`` parameter, every command's ``--task``, the
Python API) the name is resolved here, once, at start-up:

- a built-in name (:data:`BUILTIN`: ``pendulum``, ``cartpole``, ``linear_covariance``);
- a name registered by an installed package under the entry-point group
  :data:`ENTRY_POINT_GROUP` (``i2c_ros.tasks``), e.g. in its ``setup.py``:
  ``entry_points={'i2c_ros.tasks': ['acrobot = my_robots.acrobot:make_task']}``;
- an import path ``package.module:factory`` (``factory`` may be dotted) of a module on
  ``sys.path``.

The factory is called with ``task_args`` (a mapping, or its YAML/JSON text as the ROS
parameter and ``--task-args`` give it) and must return an :class:`~i2c_ros.tasks.Task`,
which is validated (:func:`~i2c_ros.tasks.validation.validate_task`). Every failure - an
unknown name, a module that does not import, a factory that raises or returns something
else, a malformed task - is one :class:`~i2c_ros.tasks.validation.TaskError` line.
"""
from __future__ import annotations

import importlib
import inspect
import json
from collections.abc import Callable, Mapping
from importlib import metadata
from typing import Any

from i2c_ros.tasks.cartpole import cartpole
from i2c_ros.tasks.linear import linear_covariance
from i2c_ros.tasks.pendulum import pendulum
from i2c_ros.tasks.robots import double_pendulum, ur5_reach, urdf_task
from i2c_ros.tasks.task import Task
from i2c_ros.tasks.validation import TaskError, validate_task

Factory = Callable[..., Task]
ENTRY_POINT_GROUP = 'i2c_ros.tasks'
BUILTIN: dict[str, Factory] = {
    'pendulum': pendulum, 'cartpole': cartpole, 'linear_covariance': linear_covariance,
    'double_pendulum': double_pendulum, 'ur5_reach': ur5_reach, 'urdf': urdf_task}


def installed() -> dict[str, metadata.EntryPoint]:
    """Task factories registered by installed packages, by name (built-ins excluded)."""
    try:
        points = metadata.entry_points(group=ENTRY_POINT_GROUP)
    except Exception:  # noqa: BLE001 - a broken distribution must not hide the built-ins
        return {}
    return {p.name: p for p in points if p.name not in BUILTIN}


def names() -> list[str]:
    """Every task name that resolves without an import path."""
    return [*BUILTIN, *sorted(installed())]


def _import_path(spec: str) -> Factory:
    module_name, _, attribute = spec.partition(':')
    if not module_name or not attribute:
        raise TaskError(f"task {spec!r}: an import path is 'package.module:factory'")
    try:
        target: Any = importlib.import_module(module_name)
    except Exception as error:  # noqa: BLE001 - importing user code may raise anything
        raise TaskError(f'task {spec!r}: cannot import {module_name!r} '
                        f'({type(error).__name__}: {error})') from None
    for part in attribute.split('.'):
        if not hasattr(target, part):
            raise TaskError(f'task {spec!r}: {module_name!r} has no {attribute!r}')
        target = getattr(target, part)
    return _callable(spec, target)


def _callable(spec: str, target: Any) -> Factory:
    if not callable(target):
        raise TaskError(f'task {spec!r} is a {type(target).__name__}, not a factory')
    return target  # type: ignore[no-any-return]


def resolve(spec: str) -> Factory:
    """The factory a task name or import path stands for; :class:`TaskError` if none."""
    if not isinstance(spec, str) or not spec.strip():
        raise TaskError(f'a task is a name or package.module:factory, got {spec!r}')
    spec = spec.strip()
    if spec in BUILTIN:
        return BUILTIN[spec]
    if ':' in spec:
        return _import_path(spec)
    plugins = installed()
    if spec in plugins:
        try:
            return _callable(spec, plugins[spec].load())
        except TaskError:
            raise
        except Exception as error:  # noqa: BLE001 - loading user code may raise anything
            raise TaskError(f'task {spec!r}: its entry point {plugins[spec].value!r} does '
                            f'not load ({type(error).__name__}: {error})') from None
    raise TaskError(f"unknown task {spec!r}; choose one of {', '.join(names())}, "
                    "or give package.module:factory")


def parse_task_args(text: str | Mapping[str, Any] | None) -> dict[str, Any]:
    """``task_args`` as a mapping: given as one, or as YAML (or JSON) text; empty: ``{}``."""
    if text is None:
        return {}
    if isinstance(text, Mapping):
        return dict(text)
    if not isinstance(text, str):
        raise TaskError(f'task_args must be a mapping or its YAML/JSON text, got {text!r}')
    if not text.strip():
        return {}
    value = _load_text(text)
    if value is None:
        return {}
    if not isinstance(value, dict) or not all(isinstance(k, str) for k in value):
        raise TaskError(f'task_args must be a mapping of argument names to values, got {text!r}')
    return value


def _load_text(text: str) -> Any:
    """YAML (which reads JSON too) where PyYAML is installed, else JSON."""
    try:
        import yaml
    except ImportError:
        try:
            return json.loads(text)
        except ValueError as error:
            raise TaskError(f'task_args is not valid JSON: {error}') from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as error:
        first = str(error).splitlines()[0] if str(error) else 'parse error'
        raise TaskError(f'task_args is not valid YAML/JSON: {first}') from None


def _accepts(factory: Factory, name: str) -> bool:
    try:
        parameters = inspect.signature(factory).parameters
    except (TypeError, ValueError):
        return False
    return name in parameters or any(p.kind is inspect.Parameter.VAR_KEYWORD
                                     for p in parameters.values())


def make(spec: str, task_args: str | Mapping[str, Any] | None = None,
         optional: Mapping[str, Any] | None = None, **options: Any) -> Task:
    """Build and validate the task ``spec`` names (module docstring).

    ``task_args`` and ``options`` are keyword arguments of the factory (``options`` win);
    ``optional`` ones (such as a command's ``seed``) are passed only to a factory that
    takes them. A factory that raises or returns a malformed task gives :class:`TaskError`.
    """
    factory = resolve(spec)
    kwargs = {**parse_task_args(task_args), **options}
    given = sorted(kwargs)
    for name, value in (optional or {}).items():
        if name not in kwargs and _accepts(factory, name):
            kwargs[name] = value
    try:
        task = factory(**kwargs)
    except TypeError as error:
        if not given or 'argument' not in str(error):
            raise TaskError(f'task {spec!r}: the factory raised TypeError: {error}') from None
        raise TaskError(f'task {spec!r}: bad task_args {given}: {error}') from None
    except Exception as error:  # noqa: BLE001 - user factories may raise anything
        raise TaskError(f'task {spec!r}: the factory raised {type(error).__name__}: '
                        f'{error}') from None
    try:
        validate_task(task)
    except TaskError as error:
        raise TaskError(f'task {spec!r}: {error}') from None
    return task
