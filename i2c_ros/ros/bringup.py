"""How the planner and the simulator are started: one description for the three ways.

``ros2 launch i2c_ros demo.launch.py`` (``launch/demo.launch.py``), ``i2c-ros demo``
(:mod:`i2c_ros.commands.demo`) and the reliability harness (:mod:`i2c_ros.reliability.loop`)
start the same pair, ``planner_node`` and ``simulator_node``, with a task's parameter file
(the shipped ``config/<task>.yaml``, :mod:`i2c_ros.ros.share`). What they share is here:

- :func:`arguments`: the launch arguments as one table (name, default, description,
  type), which the launch file declares as they are;
- :func:`node_specs`: the two nodes as :class:`NodeSpec` (executable, node name,
  namespace, parameters) from a task, its parameter file and what the caller sets;
  :func:`launch_specs` the same from the launch arguments' texts; :func:`executor_specs`
  the three nodes of the robot-side arrangement (the planner's policy executed by
  ``executor_node``, whose commands drive the simulator). The parameter file is
  read here and its values handed over with the rest, so that they apply under any
  namespace (a file's ``planner_node:`` entry names the node at the root namespace only);
- for our own runs as child processes: :func:`command_line` (``python -m
  i2c_ros.ros.<node> --ros-args ...``), :func:`environment` (a private domain,
  :mod:`i2c_ros.ros.processes`), :func:`start` and :func:`wait_until_ready`.

No ROS imports (PyYAML is imported when a parameter file is read), so that the launch
file and the ROS-free callers can use it. Bad input is one :class:`BringupError` line.
"""
from __future__ import annotations

import dataclasses
import json
import re
import subprocess
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from i2c_ros.ros.processes import ChildProcesses, private_ros_env, wait_for_log
from i2c_ros.ros.share import config_path, shipped_tasks
from i2c_ros.wire import names

READY_LOG = {names.PLANNER_NODE: 'ready', names.SIMULATOR_NODE: 'planner matched',
             names.EXECUTOR_NODE: 'ready'}
"""The log text that says a node is up: the planner active (warmed up), the simulator
stepping with a matched planner (``wait_for_planner``)."""

TRUE_TEXTS = ('1', 'true', 'yes')
"""The texts of a true launch argument (any case); every other text is false."""

EVERY_NODE = '/**'
"""The key of a parameter file's entry for every node."""

_EXPONENT_FLOAT = re.compile(r'^[-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)[eE][-+]?[0-9]+$')
"""A number such as ``1e-5``: a string to PyYAML (YAML 1.1), a double to rcl."""


class BringupError(ValueError):
    """The nodes cannot be described (one readable line).

    A task without a shipped parameter file, a bad launch argument or parameter file.
    """


@dataclass(frozen=True)
class Argument:
    """A launch argument, ``NAME:=TEXT`` on the ``ros2 launch`` command line."""

    name: str
    default: str
    description: str
    kind: type = str
    """What :meth:`parse` makes of the text: ``str``, ``bool`` or ``float``."""

    def parse(self, text: str) -> str | bool | float:
        """The value of ``text`` (a ``bool`` is true for :data:`TRUE_TEXTS`)."""
        if self.kind is bool:
            return text.lower() in TRUE_TEXTS
        if self.kind is float:
            try:
                return float(text)
            except ValueError:
                raise BringupError(f'{self.name}:={text} is not a number') from None
        return text


def arguments() -> tuple[Argument, ...]:
    """The launch arguments (the tasks offered are those with a shipped parameter file)."""
    return (
        Argument('task', 'pendulum', 'task with a shipped parameter file config/<task>.yaml: '
                 + ', '.join(shipped_tasks())),
        Argument('task_args', '', "keyword arguments of the task factory as YAML, e.g. "
                 "'{horizon: 80}'; empty: those of the parameter file"),
        Argument('bag_path', '', 'MCAP file; empty: bags/<task>-<UTC time>.mcap'),
        Argument('namespace', '', 'namespace of both nodes, e.g. /robot1'),
        Argument('sim_time', 'false', 'the simulator publishes /clock, both use it', bool),
        Argument('time_scale', '1.0', 'plant seconds per wall second', float),
        Argument('command_format', 'joint_state',
                 'joint_state, float64_array or joint_trajectory'),
        Argument(names.CONTROL_SOURCE, names.CONTROL_SOURCE_COMMAND,
                 "the simulator's input: " + ' or '.join(names.CONTROL_SOURCES)),
    )


@dataclass(frozen=True)
class NodeSpec:
    """One node to start: what ``launch_ros.actions.Node`` takes (and our command line)."""

    executable: str
    """The console script, also the module ``i2c_ros.ros.<executable>``."""
    name: str
    namespace: str
    """``''`` (the root) or an absolute namespace."""
    parameters: Mapping[str, Any]
    remaps: tuple[str, ...] = ()
    """``FROM:=TO`` topic remaps (``-r``), e.g. the planner's ``command`` moved aside."""

    @property
    def module(self) -> str:
        """The node's module, run with ``python -m``."""
        return f'i2c_ros.ros.{self.executable}'

    @property
    def ready_log(self) -> str:
        """The log text that says the node is up (:data:`READY_LOG`)."""
        return READY_LOG[self.executable]

    def with_parameters(self, **values: Any) -> NodeSpec:
        """The same spec with ``values`` set (replaced or added)."""
        return dataclasses.replace(self, parameters={**self.parameters, **values})


def _yaml_loader() -> type:
    """PyYAML's safe loader that also reads ``1e-5`` as a number, as rcl does."""
    import yaml

    class Loader(yaml.SafeLoader):
        pass

    Loader.add_implicit_resolver('tag:yaml.org,2002:float', _EXPONENT_FLOAT,
                                 list('-+0123456789.'))
    return Loader


def read_parameters(path: Path) -> dict[str, dict[str, Any]]:
    """The ``ros__parameters`` of each node of the parameter file ``path``, by node name.

    An entry for ``/**`` (every node) comes first under each name, then that of ``NAME``
    or ``/NAME``. A number is read as rcl reads it (``1e-5`` too).
    """
    import yaml

    try:
        with open(path, encoding='utf-8') as handle:
            doc = yaml.load(handle, Loader=_yaml_loader())
    except OSError as err:
        raise BringupError(f'cannot read the parameter file {path}: '
                           f'{err.strerror or err}') from None
    except yaml.YAMLError as err:
        first = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise BringupError(f'the parameter file {path} is not YAML: {first}') from None
    doc = {} if doc is None else doc
    if not isinstance(doc, dict):
        raise BringupError(f'the parameter file {path} is not a mapping of node names')
    out: dict[str, dict[str, Any]] = {}
    for key, entry in doc.items():
        values = entry.get('ros__parameters', {}) if isinstance(entry, dict) else None
        if not isinstance(values, dict):
            raise BringupError(f'the parameter file {path}: {key} has no mapping '
                               'ros__parameters')
        out[str(key)] = values
    every = out.get(EVERY_NODE, {})
    nodes = {key.lstrip('/') for key in out if key != EVERY_NODE}
    return {name: {**every, **out.get(name, {}), **out.get('/' + name, {})}
            for name in nodes | {names.PLANNER_NODE, names.SIMULATOR_NODE}}


def shipped_config(task: str) -> Path:
    """The shipped parameter file of ``task``; a :class:`BringupError` lists the tasks."""
    shipped = shipped_tasks()
    if task not in shipped:
        raise BringupError(f'no shipped parameter file for task {task!r}; the tasks with one '
                           f"are {', '.join(shipped)}")
    return config_path(task)


def node_specs(task: str, config: Path | None, *, task_args: str = '', namespace: str = '',
               bag_path: str | None = None, wait_for_planner: bool = True,
               sim_time: bool | None = None, time_scale: float | None = None,
               command_format: str | None = None, control_source: str | None = None
               ) -> tuple[NodeSpec, NodeSpec]:
    """``planner_node`` and ``simulator_node`` for ``task`` with the parameter file ``config``.

    Each node gets the file's parameters (none without a file), ``task`` and, unless
    empty, ``task_args``; then what is given here, where ``None`` keeps the file's value
    (else the node's default): ``sim_time`` is the planner's ``use_sim_time`` and the
    simulator's ``publish_clock`` (its ``/clock`` drives both), ``command_format`` goes
    to both, ``wait_for_planner``, ``time_scale``, ``control_source`` and ``bag_path``
    (``''``: no recording) to the simulator.
    """
    values = read_parameters(config) if config is not None else {}
    common: dict[str, Any] = {names.TASK: task, **({'task_args': task_args} if task_args else {})}
    planner = {**values.get(names.PLANNER_NODE, {}), **common}
    simulator = {**values.get(names.SIMULATOR_NODE, {}), **common,
                 'wait_for_planner': wait_for_planner}
    for target, name, value in ((planner, 'use_sim_time', sim_time),
                                (planner, 'command_format', command_format),
                                (simulator, 'publish_clock', sim_time),
                                (simulator, 'time_scale', time_scale),
                                (simulator, 'command_format', command_format),
                                (simulator, names.CONTROL_SOURCE, control_source),
                                (simulator, 'bag_path', bag_path)):
        if value is not None:
            target[name] = value
    ns = '/' + namespace.strip('/') if namespace.strip('/') else ''
    return (NodeSpec(names.PLANNER_NODE, names.PLANNER_NODE, ns, planner),
            NodeSpec(names.SIMULATOR_NODE, names.SIMULATOR_NODE, ns, simulator))


EXECUTOR_SOURCE = 'executor'
"""``i2c-ros demo --control-source executor``: the simulator in ``control_source: command``
driven by ``executor_node``, which executes the planner's policy (:func:`executor_specs`)."""

PLANNER_COMMAND_ASIDE = f'{names.COMMAND_TOPIC}:=planner_{names.COMMAND_TOPIC}'
"""The planner's ``command`` remapped where no one listens, when the executor commands."""


def executor_specs(planner: NodeSpec, simulator: NodeSpec, config: Path | None
                   ) -> tuple[NodeSpec, NodeSpec, NodeSpec]:
    """The nodes of the executor arrangement from :func:`node_specs`' two.

    The planner keeps its parameters and publishes its policy, with its ``command`` moved
    aside (:data:`PLANNER_COMMAND_ASIDE`); ``executor_node`` takes the parameter file's
    ``executor_node`` entry, the planner's task and ``command_format``, and commands the
    simulator, which is in ``control_source: command``.
    """
    values = read_parameters(config) if config is not None else {}
    executor = {**values.get(names.EXECUTOR_NODE, {}),
                **{k: planner.parameters[k] for k in (names.TASK, 'task_args', 'command_format',
                                                      'use_sim_time')
                   if k in planner.parameters}}
    return (dataclasses.replace(planner, remaps=(*planner.remaps, PLANNER_COMMAND_ASIDE)),
            NodeSpec(names.EXECUTOR_NODE, names.EXECUTOR_NODE, planner.namespace, executor),
            simulator.with_parameters(**{names.CONTROL_SOURCE: names.CONTROL_SOURCE_COMMAND}))


def launch_specs(values: Mapping[str, str]) -> tuple[NodeSpec, NodeSpec]:
    """The two nodes from the launch arguments' texts (:func:`arguments`; absent: default).

    The task must have a shipped parameter file; an empty ``bag_path`` keeps the
    simulator's default.
    """
    table = {a.name: a for a in arguments()}
    unknown = sorted(set(values) - set(table))
    if unknown:
        raise BringupError(f"unknown launch argument {', '.join(unknown)}; the arguments are "
                           f"{', '.join(table)}")
    text = {name: values.get(name, a.default) for name, a in table.items()}
    return node_specs(text['task'], shipped_config(text['task']),
                      task_args=text['task_args'], namespace=text['namespace'],
                      bag_path=text['bag_path'] or None,
                      sim_time=bool(table['sim_time'].parse(text['sim_time'])),
                      time_scale=float(table['time_scale'].parse(text['time_scale'])),
                      command_format=text['command_format'],
                      control_source=text[names.CONTROL_SOURCE])


def ros_value(name: str, value: Any) -> str:
    """``value`` as the text of ``-p NAME:=VALUE``, which rcl reads back as the same type.

    A string is double-quoted (YAML, so it stays a string and keeps every character).
    """
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (list, tuple)) and value:
        return '[' + ', '.join(ros_value(name, v) for v in value) + ']'
    raise BringupError(f'parameter {name}: {value!r} is not a ROS parameter value')


def command_line(spec: NodeSpec, extra: Sequence[str] = (),
                 python: str = sys.executable) -> list[str]:
    """``python -m i2c_ros.ros.<node> --ros-args ...`` for ``spec``.

    The spec's name (when it is not the node's own), namespace and parameters, then the
    ``NAME:=VALUE`` texts of ``extra`` as they are (rcl's YAML), which override them.
    """
    cmd = [python, '-m', spec.module, '--ros-args']
    if spec.name != spec.executable:
        cmd += ['-r', f'__node:={spec.name}']
    if spec.namespace:
        cmd += ['-r', f'__ns:={spec.namespace}']
    for remap in spec.remaps:
        cmd += ['-r', remap]
    for name, value in spec.parameters.items():
        cmd += ['-p', f'{name}:={ros_value(name, value)}']
    for text in extra:
        cmd += ['-p', text]
    return cmd


def environment(domain_id: int) -> dict[str, str]:
    """The environment of our nodes: the private graph ``domain_id``, Fast DDS by default.

    Their output is unbuffered, since their logs are read while they run.
    """
    env = private_ros_env(domain_id)
    env.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
    env['PYTHONUNBUFFERED'] = '1'
    return env


def start(children: ChildProcesses, spec: NodeSpec, extra: Sequence[str] = (), *,
          prefix: Sequence[str] = (), log_name: str | None = None) -> subprocess.Popen[bytes]:
    """Start ``spec`` (:func:`command_line` with ``extra``) as a child of ``children``.

    ``prefix`` comes before the command (``ip netns exec NS``); the log is
    ``<log_name>.log``, by default the node's name.
    """
    return children.start([*prefix, *command_line(spec, extra)], log_name or spec.name)


def wait_until_ready(children: ChildProcesses, proc: subprocess.Popen[bytes], spec: NodeSpec,
                     timeout: float, progress: Callable[[float], None] | None = None) -> None:
    """Wait for the node's :attr:`NodeSpec.ready_log` in its log.

    A :class:`~i2c_ros.ros.processes.ChildError` if it exits first (with its reason) or
    after ``timeout`` seconds; ``progress`` as for
    :func:`~i2c_ros.ros.processes.wait_for_log`.
    """
    wait_for_log(proc, children.log_path(proc), spec.ready_log, timeout, progress)


__all__ = ['EXECUTOR_SOURCE', 'PLANNER_COMMAND_ASIDE', 'READY_LOG', 'Argument', 'BringupError',
           'NodeSpec', 'arguments', 'command_line', 'environment', 'executor_specs',
           'launch_specs', 'node_specs', 'read_parameters', 'ros_value', 'shipped_config',
           'start', 'wait_until_ready']
