"""The planner node's ROS parameters, generated from :mod:`i2c_ros.options`.

The solver and planner options (method page sections 2-6) come from
:data:`~i2c_ros.options.OPTIONS` with their defaults, ranges, choices and descriptions; the
node's own parameters (:data:`NODE`: the task, the replan timer, the published plan and
the state timeouts) are declared here the same way, as :class:`~i2c_ros.options.Option`
records. :func:`declare` declares them with ``ParameterDescriptor`` (ranges as
``FloatingPointRange``/``IntegerRange``); :func:`validate` refuses bad values with a
reason, as the parameter services report it; :func:`planner_options` turns the node's
values into the :class:`~i2c_ros.options.PlannerOptions` of its receding-horizon planner.
"""
from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType

from i2c_ros.options import OPTIONS, Option, PlannerOptions

NODE = (
    Option('task', 'pendulum', 'The task the planner controls: a built-in (pendulum, '
           'cartpole), a task plugin installed under the i2c_ros.tasks entry points, or '
           'package.module:factory. Loaded once at start-up.', read_only=True),
    Option('task_args', '', 'Keyword arguments of the task factory, as YAML or JSON text '
           "(e.g. '{horizon: 80}'); empty for none.", read_only=True),
    Option('replan_rate', 20.0, 'Replanning timer rate in Hz.', 0.5, 500.0),
    Option('replan_trigger', 'timer', "What starts a replan: the timer at replan_rate, or "
           "'state': a new state, polled at 4 x replan_rate and replanned at most at "
           "replan_rate (starts at most a quarter period after the state).",
           choices=('timer', 'state')),
    Option('plan_points', 101, 'Most points of a published plan (every k-th step is sent); '
           '0 sends every step.', 0, 100000),
    Option('state_timeout', 0.5, 'Seconds without a state before commands go to zero effort.',
           0.01, 60.0, applies='at once'),
    Option('max_state_age', 1.0, 'States stamped more than this many seconds before the '
           'receive time are refused.', 0.001, 60.0, applies='at once'),
)
"""The node's own parameters: not options of the solver or the planner."""

OFFLINE_ONLY = ('smooth_terminal', 'covariance_control')
"""Solver options the node does not declare: an ablation, and covariance control (the
node's tasks have no covariance target)."""

PLANNER = NODE[:2] + tuple(o for o in OPTIONS.values() if o.name not in OFFLINE_ONLY) \
    + NODE[2:]
BY_NAME = {s.name: s for s in PLANNER}

_TYPES = {bool: ParameterType.PARAMETER_BOOL, int: ParameterType.PARAMETER_INTEGER,
          float: ParameterType.PARAMETER_DOUBLE, str: ParameterType.PARAMETER_STRING}


def parameter_type(spec: Option) -> int:
    """The ROS parameter type of the default."""
    return _TYPES[spec.kind]


def descriptor(spec: Option) -> ParameterDescriptor:
    """The descriptor shown by ``ros2 param describe``."""
    text = spec.help() + (' Read-only.' if spec.read_only else f' Applies {spec.applies}.')
    kind = parameter_type(spec)
    d = ParameterDescriptor(name=spec.name, type=kind, description=text,
                            read_only=spec.read_only)
    if spec.low is not None and spec.high is not None:
        if kind == ParameterType.PARAMETER_DOUBLE:
            d.floating_point_range = [FloatingPointRange(
                from_value=float(spec.low), to_value=float(spec.high), step=0.0)]
        elif kind == ParameterType.PARAMETER_INTEGER:
            d.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high),
                                            step=1)]
    return d


def declare(node: Any, specs: Iterable[Option] = PLANNER,
            overrides: Mapping[str, object] | None = None) -> dict[str, Any]:
    """Declare ``specs`` on ``node``; returns their current values by name (typed by ROS)."""
    overrides = overrides or {}
    values = {}
    for spec in specs:
        default = overrides.get(spec.name, spec.default)
        param = node.declare_parameter(spec.name, default, descriptor(spec))
        values[spec.name] = param.value
    return values


def validate(changes: Mapping[str, object]) -> str | None:
    """The first reason a set of changes is refused, or ``None``."""
    for name, value in changes.items():
        spec = BY_NAME.get(name)
        if spec is None:
            continue
        if spec.read_only:
            return f'{name} is read-only'
        reason = spec.check(value)
        if reason:
            return reason
    return None


def planner_options(values: Mapping[str, object]) -> PlannerOptions:
    """The planner's options from the node's parameter values (the node's own are left out).

    Raises :class:`~i2c_ros.options.OptionsError` (a ``ValueError``) for a bad value.
    """
    return PlannerOptions.from_mapping({k: v for k, v in values.items() if k in OPTIONS})
