"""Tasks by name: the built-ins, installed plugins and import paths ``package.module:factory``.

Wherever a task is named (the nodes' ``task`` parameter, every command's ``--task``, the
Python API) the name is resolved here, once, at start-up:

- a built-in name (:data:`BUILTIN`: ``pendulum``, ``cartpole``, ``linear_covariance``);
- a name registered by an installed package under the entry-point group
  :data:`ENTRY_POINT_GROUP` (``i2c_ros.tasks``), e.g. in its ``setup.py``:
  ``entry_points={'i2c_ros.tasks': ['acrobot = my_robots.acrobot:make_task']}``;
- an import path ``package.module:factory`` (``factory`` may be dotted) of a module on
  ``sys.path``.

The factory is called with ``task_args`` (a mapping, or its JSON/YAML text as the ROS
parameter and ``--task-args`` give it) and must return an :class:`~i2c_ros.tasks.Task`,
which is validated (:func:`~i2c_ros.tasks.validation.validate_task`). Every failure - an
unknown name, a module that does not import, a task argument of the wrong type, a factory
that raises or returns something else, a malformed task - is one
:class:`~i2c_ros.tasks.validation.TaskError` line.

Text (:func:`parse_task_args`) that starts with ``{`` is read as JSON first; other text,
and a ``{...}`` that is not JSON (YAML's ``{horizon: 80}``), as YAML with PyYAML's safe
loader and YAML 1.2's floats: ``1e-06``, ``1e4``, ``1.0e5`` and ``-.5`` are numbers, as in
JSON, where YAML 1.1 reads them as strings (integers and booleans keep YAML 1.1's rules).

Before the factory is called, each argument is checked against the factory's annotation
of it (:func:`check_arguments`): numbers (an int is a float; a bool is not a number),
strings, booleans, sequences and mappings of those, ``Optional`` and unions; an argument
whose default is ``None`` may be ``None``. Other annotations (arrays, callables, a type
the check does not know) and unannotated arguments pass unchecked, to the factory; the
arguments of ``ur5_reach``, ``double_pendulum`` and ``mjcf_arm_reach`` are those of
``urdf_task`` (:data:`FORWARDS`).
"""
from __future__ import annotations

import functools
import importlib
import inspect
import json
import numbers
import re
import types
import typing
from collections.abc import Callable, Mapping, Sequence
from importlib import metadata
from typing import Any

import numpy as np

from i2c_ros.tasks.cartpole import cartpole
from i2c_ros.tasks.linear import linear_covariance
from i2c_ros.tasks.pendulum import pendulum
from i2c_ros.tasks.robots import (
    double_pendulum,
    mjcf_arm_reach,
    ur5_reach,
    ur5_reach_limited,
    urdf_task,
)
from i2c_ros.tasks.task import Task
from i2c_ros.tasks.validation import TaskError, validate_task

Factory = Callable[..., Task]
ENTRY_POINT_GROUP = 'i2c_ros.tasks'
BUILTIN: dict[str, Factory] = {
    'pendulum': pendulum, 'cartpole': cartpole, 'linear_covariance': linear_covariance,
    'double_pendulum': double_pendulum, 'ur5_reach': ur5_reach,
    'ur5_reach_limited': ur5_reach_limited, 'mjcf_arm_reach': mjcf_arm_reach, 'urdf': urdf_task}
FORWARDS: dict[Factory, Factory] = {double_pendulum: urdf_task, ur5_reach: urdf_task,
                                    ur5_reach_limited: urdf_task, mjcf_arm_reach: urdf_task}
"""Built-ins that pass their keyword arguments (``**changes``) on to another factory, whose
annotations :func:`check_arguments` checks them against."""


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


YAML12_FLOAT = re.compile(r'''^(?:[-+]?(?:[0-9]+\.[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?
    |[-+]?[0-9]+[eE][-+]?[0-9]+
    |[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$''', re.X)
"""A float of YAML 1.2's core schema that has a point or an exponent (``1e-06``, ``-.5``)."""


def _load_text(text: str) -> Any:
    """JSON for text that starts with ``{`` and is JSON; else YAML (module docstring).

    Without PyYAML, JSON only.
    """
    if text.lstrip().startswith('{'):
        try:
            return json.loads(text)
        except ValueError:
            pass
    try:
        import yaml
    except ImportError:
        try:
            return json.loads(text)
        except ValueError as error:
            raise TaskError(f'task_args is not valid JSON: {error}') from None
    try:
        return yaml.load(text, Loader=_yaml12_loader())
    except yaml.YAMLError as error:
        first = str(error).splitlines()[0] if str(error) else 'parse error'
        raise TaskError(f'task_args is not valid YAML/JSON: {first}') from None


@functools.cache
def _yaml12_loader() -> Any:
    """PyYAML's safe loader that also reads :data:`YAML12_FLOAT` as a float.

    The resolver comes after YAML 1.1's, so it decides only what they leave a string.
    """
    import yaml

    class Loader(yaml.SafeLoader):  # type: ignore[misc]
        pass

    Loader.add_implicit_resolver('tag:yaml.org,2002:float', YAML12_FLOAT,
                                 list('-+0123456789.'))
    return Loader


SEQUENCES = (list, tuple, Sequence)
"""Annotation origins read as "a list of ..." (``list[float]``, ``tuple[str, ...]``)."""
MAPPINGS = (dict, Mapping)
"""Annotation origins read as "a mapping of ... to ..."."""
_SCALARS: dict[Any, tuple[str, str]] = {
    bool: ('true or false', 'booleans'), int: ('an integer', 'integers'),
    float: ('a number', 'numbers'), str: ('a string', 'strings'),
    type(None): ('null', 'nulls')}
"""What a scalar annotation needs, in the singular and in the plural."""


def _fits_scalar(hint: Any, value: Any) -> bool:
    """Whether ``value`` is of the scalar type ``hint`` (an int is a float, a bool neither)."""
    if hint is bool:
        return isinstance(value, (bool, np.bool_))
    if hint is int:
        return isinstance(value, numbers.Integral) and not isinstance(value, bool)
    if hint is float:
        return isinstance(value, numbers.Real) and not isinstance(value, bool)
    if hint is str:
        return isinstance(value, str)
    return value is None


def _members(hint: Any) -> tuple[Any, ...] | None:
    """The members of a union annotation (``Optional[X]``, ``X | None``), else None."""
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        return typing.get_args(hint)
    return None


def _elements(hint: Any) -> tuple[Any, ...] | None:
    """What the elements of a sequence annotation are (``()``: anything), else None.

    A variable-length tuple and a list have one element type, a fixed tuple one per place.
    """
    origin = typing.get_origin(hint) or hint
    if not isinstance(origin, type) or not issubclass(origin, SEQUENCES) \
            or issubclass(origin, str):
        return None
    args = typing.get_args(hint)
    if origin is tuple and len(args) == 2 and args[1] is Ellipsis:
        return args[:1]
    return args


def _known(hint: Any) -> bool:
    """Whether :func:`_fits` checks ``hint`` (every part of it a type the check knows)."""
    members = _members(hint)
    if members is not None:
        return all(_known(m) for m in members)
    if hint in _SCALARS:
        return True
    origin = typing.get_origin(hint) or hint
    if _elements(hint) is not None or (isinstance(origin, type) and issubclass(origin, MAPPINGS)):
        return all(_known(a) for a in typing.get_args(hint))
    return typing.get_origin(hint) is typing.Literal


def _fits(hint: Any, value: Any) -> bool:
    """Whether ``value`` fits the annotation ``hint``; true for a hint not :func:`_known`."""
    if not _known(hint):
        return True
    members = _members(hint)
    if members is not None:
        return any(_fits(m, value) for m in members)
    if hint in _SCALARS:
        return _fits_scalar(hint, value)
    if typing.get_origin(hint) is typing.Literal:
        return value in typing.get_args(hint)
    elements = _elements(hint)
    if elements is not None:
        if isinstance(value, np.ndarray):
            value = value.tolist()
        if not isinstance(value, (list, tuple)):
            return False
        if len(elements) > 1:
            return len(value) == len(elements) and all(map(_fits, elements, value))
        return not elements or all(_fits(elements[0], v) for v in value)
    if not isinstance(value, Mapping):
        return False
    args = typing.get_args(hint)
    return not args or all(_fits(args[0], k) and _fits(args[1], v) for k, v in value.items())


def _describe(hint: Any, plural: bool = False) -> str:
    """What the annotation ``hint`` needs, in words ("a number or a list of numbers")."""
    members = _members(hint)
    if members is not None:
        words = [_describe(m, plural) for m in members if m is not type(None)]
        words += [_describe(type(None), plural)] if type(None) in members else []
        return ', '.join(words[:-1]) + ' or ' + words[-1] if len(words) > 1 else words[0]
    if hint in _SCALARS:
        return _SCALARS[hint][plural]
    if typing.get_origin(hint) is typing.Literal:
        return 'one of ' + ', '.join(repr(a) for a in typing.get_args(hint))
    elements = _elements(hint)
    kind = 'lists' if plural else 'a list'
    if elements is not None:
        if len(elements) > 1 and len(set(elements)) == 1:
            return f'{kind} of {len(elements)} {_describe(elements[0], True)}'
        if len(elements) > 1:
            return f'{kind} of ' + ', '.join(_describe(e) for e in elements)
        return f'{kind} of {_describe(elements[0], True)}' if elements else kind
    args = typing.get_args(hint)
    kind = 'mappings' if plural else 'a mapping'
    return f'{kind} of {_describe(args[0], True)} to {_describe(args[1], True)}' if args else kind


def _hints(factory: Factory) -> dict[str, tuple[Any, Any]]:
    """Each keyword argument's annotation and default, for the arguments a function annotates.

    Empty for a factory that is not a function or whose annotations do not resolve.
    """
    target = inspect.unwrap(factory)
    if not (inspect.isfunction(target) or inspect.ismethod(target)):
        return {}
    try:
        hints = typing.get_type_hints(target)
        parameters = inspect.signature(target).parameters
    except Exception:  # noqa: BLE001 - an annotation may name anything; then no check
        return {}
    kinds = (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
    return {name: (hints[name], p.default) for name, p in parameters.items()
            if p.kind in kinds and name in hints}


def check_arguments(spec: str, factory: Factory, kwargs: Mapping[str, Any]) -> None:
    """Raise :class:`TaskError` for the first argument that does not fit its annotation.

    ``None`` fits an argument whose default is ``None`` (module docstring).
    """
    expected = {**(_hints(FORWARDS[factory]) if factory in FORWARDS else {}), **_hints(factory)}
    for name, value in kwargs.items():
        if name not in expected:
            continue
        hint, default = expected[name]
        if (value is None and default is None) or _fits(hint, value):
            continue
        raise TaskError(f'task {spec!r}: task_args {name} needs {_describe(hint)}, got '
                        f'{value!r} ({type(value).__name__})')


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
    takes them. An argument that does not fit the factory's annotation
    (:func:`check_arguments`), a factory that raises or returns a malformed task give
    :class:`TaskError`.
    """
    factory = resolve(spec)
    kwargs = {**parse_task_args(task_args), **options}
    given = sorted(kwargs)
    for name, value in (optional or {}).items():
        if name not in kwargs and _accepts(factory, name):
            kwargs[name] = value
    check_arguments(spec, factory, kwargs)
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
