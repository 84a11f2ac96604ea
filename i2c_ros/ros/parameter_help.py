"""``planner_node --help``, ``simulator_node --help`` and the README's parameter tables.

Both are made from the nodes' one declaration: :data:`i2c_ros.ros.parameters.PLANNER`
(the solver and planner options of :mod:`i2c_ros.solver.options` and the node's own) with
``joint_names``, and :data:`i2c_ros.ros.simulator_parameters.SIMULATOR`. Each parameter is
shown with its type, default, range or choices, when a change applies and its
description. Nothing here starts ROS: ``--help`` prints and the process exits 0 before
``rclpy.init``.
"""
from __future__ import annotations

import textwrap
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from i2c_ros.ros import parameters, simulator_parameters
from i2c_ros.solver.options import Option
from i2c_ros.wire import names

HELP_FLAGS = ('-h', '--help')

_TYPES = {bool: 'bool', int: 'integer', float: 'double', str: 'string'}

QOS_TOPICS = {
    names.PLANNER_NODE: 'state (subscription), command, command_covariance, plan, '
                        'plan_markers (publisher)',
    names.SIMULATOR_NODE: 'state, /clock (publisher), command (subscription)',
}
"""The topics whose QoS each node takes from ``qos_overrides.*`` parameters."""

SUMMARY = {
    names.PLANNER_NODE: 'Receding-horizon i2c planner (a lifecycle node): answers every '
                        'message on the `state` topic with one on `command`, replans on a '
                        'timer or on new states, publishes `plan`, `plan_markers` and '
                        '`/diagnostics`.',
    names.SIMULATOR_NODE: "Steps a task's stochastic plant, holds the latest message on "
                          '`command`, publishes `state` (and `/clock` with publish_clock) '
                          'and records an MCAP bag.',
}


@dataclass(frozen=True)
class Entry:
    """One parameter as help and the README show it (every field is display text)."""

    name: str
    type: str
    default: str
    range: str
    """``[low, high]``, or ``''``."""
    choices: str
    """The allowed values, comma-separated, or ``''``."""
    applies: str
    description: str


def _value(value: object) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        return f'{value:g}' if abs(value) >= 1e-4 or value == 0 else f'{value:.0e}'
    if isinstance(value, str):
        return repr(value)
    return str(value)


def entry(spec: Option, default: str | None = None, kind: str | None = None) -> Entry:
    """The :class:`Entry` of an option record (``default``, ``kind``: shown instead)."""
    bounds = f'[{_value(spec.low)}, {_value(spec.high)}]' \
        if spec.low is not None and spec.high is not None else ''
    text = spec.description + (' A change restarts the plan cold.' if spec.cold else '')
    return Entry(spec.name, kind or _TYPES[spec.kind],
                 default if default is not None else _value(spec.default), bounds,
                 ', '.join(spec.choices), 'read-only' if spec.read_only else spec.applies,
                 text)


def planner_entries() -> list[Entry]:
    """Every parameter ``planner_node`` declares, in declaration order."""
    joints = Entry(parameters.JOINT_NAMES, 'string[]', "unset: the task's joint names", '',
                   '', parameters.AT_CONFIGURE, parameters.JOINT_NAMES_HELP)
    return [entry(spec) for spec in parameters.PLANNER] + [joints]


def simulator_entries() -> list[Entry]:
    """Every parameter ``simulator_node`` declares, in declaration order."""
    shown = {name: text for name, (text, _) in simulator_parameters.TASK_DEFAULTS.items()}
    return [entry(spec, shown.get(spec.name),
                  'double[]' if spec.name in simulator_parameters.ARRAYS else None)
            for spec in simulator_parameters.SIMULATOR]


ENTRIES = {names.PLANNER_NODE: planner_entries, names.SIMULATOR_NODE: simulator_entries}


def standard_parameters(node: str) -> str:
    """The standard ROS parameters a node also takes (sim time, QoS overrides)."""
    return ('use_sim_time (bool, default false, read-only): follow /clock (rclpy). '
            'qos_overrides.<topic>.<publisher|subscription>.<history|depth|reliability> '
            f'(read-only), with <topic> fully qualified, for {QOS_TOPICS[node]}.')


def wants_help(argv: Sequence[str]) -> bool:
    """Whether ``argv`` (without the program) asks for help before any ``--ros-args``."""
    for arg in argv:
        if arg == '--ros-args':
            return False
        if arg in HELP_FLAGS:
            return True
    return False


def help_text(node: str, width: int = 88) -> str:
    """The text of ``<node> --help``: usage, summary and every parameter."""
    indent = ' ' * 6
    lines = [f'usage: {node} [-h] [--ros-args [-p NAME:=VALUE ...] [--params-file YAML] '
             '[-r FROM:=TO ...]]', '',
             textwrap.fill(SUMMARY[node].replace('`', ''), width), '',
             'Parameters (type, default, range or choices; when a change applies):']
    for e in ENTRIES[node]():
        head = f'  {e.name}  {e.type}, default {e.default}'
        head += f', range {e.range}' if e.range else ''
        head += f', one of {e.choices}' if e.choices else ''
        lines.append(f'{head}; {e.applies}')
        lines.append(textwrap.fill(e.description, width, initial_indent=indent,
                                   subsequent_indent=indent))
    lines += ['', textwrap.fill('Also: ' + standard_parameters(node), width), '',
              textwrap.fill('Set them with -p NAME:=VALUE or a --params-file (the shipped '
                            'config/<task>.yaml); an integer is taken for a double. At run '
                            "time: ros2 param set /" + node + ' NAME VALUE (read-only ones '
                            'are refused).', width)]
    return '\n'.join(lines)


def _cell(text: str) -> str:
    return text.replace('|', '\\|').replace('\n', ' ')


def markdown_table(entries: Iterable[Entry]) -> str:
    """The README's table of ``entries``."""
    rows = ['| name | type | default | range or choices | applies | meaning |',
            '|---|---|---|---|---|---|']
    for e in entries:
        default = f'`{e.default}`' if e.default.startswith("'") or e.default[:1].isdigit() \
            or e.default in ('true', 'false') else e.default
        allowed = e.range or ', '.join(f'`{c}`' for c in e.choices.split(', ') if c)
        rows.append(f'| `{e.name}` | {e.type} | {_cell(default)} | {_cell(allowed)} | '
                    f'{_cell(e.applies)} | {_cell(e.description)} |')
    return '\n'.join(rows)


def print_help_if_asked(node: str, argv: Sequence[str]) -> bool:
    """Print ``<node> --help`` when ``argv`` asks for it; returns whether it did."""
    if not wants_help(argv):
        return False
    print(help_text(node))
    return True


__all__ = ['ENTRIES', 'Entry', 'entry', 'help_text',
           'markdown_table', 'planner_entries', 'print_help_if_asked', 'simulator_entries',
           'standard_parameters', 'wants_help']
