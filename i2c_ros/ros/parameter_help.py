"""``planner_node --help``, ``simulator_node --help``, ``executor_node --help``, the node tables.

The parameters are made from the nodes' one declaration:
:data:`i2c_ros.ros.parameters.PLANNER` (the solver and planner options of
:mod:`i2c_ros.solver.options` and the node's own) with ``joint_names``,
:data:`i2c_ros.ros.simulator_parameters.SIMULATOR`, and
:data:`i2c_ros.ros.executor_parameters.EXECUTOR` with ``joint_names``. Each parameter is
shown with its type, default, range or choices, when a change applies and its
description. The topics (:data:`TOPICS`) are shown with their message, their QoS from
:mod:`i2c_ros.ros.qos` and whether the ``qos_overrides.*`` parameters change it
(:data:`i2c_ros.ros.qos.OVERRIDABLE`); ``test/ros/test_parameter_help.py`` checks both
against the entities the nodes create. ``i2c-ros readme`` writes the tables into
``docs/nodes.md``. Nothing here starts ROS: ``--help`` prints and the process exits 0
before ``rclpy.init``.
"""
from __future__ import annotations

import textwrap
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from rclpy.qos import QoSProfile

from i2c_ros.ros import executor_parameters, parameters, qos, simulator_parameters
from i2c_ros.solver.options import Option
from i2c_ros.wire import names

HELP_FLAGS = ('-h', '--help')

_TYPES = {bool: 'bool', int: 'integer', float: 'double', str: 'string'}


def qos_topics(node: str) -> str:
    """The topics whose QoS ``node`` takes from ``qos_overrides.*``, as text."""
    return ', '.join(f'{topic} ({entity})' for topic, entity in qos.OVERRIDABLE[node])

SUMMARY = {
    names.PLANNER_NODE: 'Receding-horizon i2c planner (a lifecycle node): answers every '
                        'message on the `state` topic with one on `command`, replans on a '
                        'timer or on new states, takes goals on `goal_pose` and `goal_joints`, '
                        'publishes `policy`, `plan`, `plan_markers` and `/diagnostics`.',
    names.SIMULATOR_NODE: "Steps a task's stochastic plant, holds the latest message on "
                          '`command`, publishes `state` (and `/clock` with publish_clock, '
                          '`robot_markers` for URDF tasks) and records an MCAP bag, the '
                          "planner's goals among its topics.",
    names.EXECUTOR_NODE: "Executes the planner's `policy` beside a robot (a lifecycle node): "
                         'answers every message on `state` at once with the held policy\'s '
                         'command on `command`, zero effort when the policy is stale, and '
                         'reports its latency on `/diagnostics`.',
}


@dataclass(frozen=True)
class Entry:
    """One parameter as help and docs/nodes.md show it (every field is display text)."""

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
    joints = Entry(parameters.JOINT_NAMES, 'string[]', '[]', '', '', parameters.AT_CONFIGURE,
                   parameters.JOINT_NAMES_HELP)
    return [entry(spec) for spec in parameters.PLANNER] + [joints]


def simulator_entries() -> list[Entry]:
    """Every parameter ``simulator_node`` declares, in declaration order."""
    shown = {name: text for name, (text, _) in simulator_parameters.TASK_DEFAULTS.items()}
    return [entry(spec, shown.get(spec.name),
                  'double[]' if spec.name in simulator_parameters.ARRAYS else None)
            for spec in simulator_parameters.SIMULATOR]


def executor_entries() -> list[Entry]:
    """Every parameter ``executor_node`` declares, in declaration order."""
    joints = Entry(parameters.JOINT_NAMES, 'string[]', '[]', '', '', 'read at configure',
                   parameters.JOINT_NAMES_HELP.split(' Applies')[0])
    return [entry(spec) for spec in executor_parameters.EXECUTOR] + [joints]


ENTRIES = {names.PLANNER_NODE: planner_entries, names.SIMULATOR_NODE: simulator_entries,
           names.EXECUTOR_NODE: executor_entries}


@dataclass(frozen=True)
class Topic:
    """One topic of a node as the node reference shows it."""

    name: str
    """As the node names it: relative (under its namespace), absolute, or ``~/`` private."""
    entity: str
    """:data:`~i2c_ros.ros.qos.PUBLISHER` or :data:`~i2c_ros.ros.qos.SUBSCRIPTION`."""
    type: str
    """The message type, ``pkg/msg/Name``; a phrase where a parameter chooses it."""
    qos: QoSProfile | str
    """The profile the node creates it with; a phrase where rclpy or rcl chooses it."""
    when: str
    holder: str = ''
    """The node of the process that holds it when not the one described (``_control``...)."""
    optional: bool = False
    """Whether it exists only under the condition ``when`` names."""


_PUB, _SUB = qos.PUBLISHER, qos.SUBSCRIPTION
_JOINT_STATE, _ARRAY = 'sensor_msgs/msg/JointState', 'std_msgs/msg/Float64MultiArray'
_TRAJECTORY, _DIAGNOSTICS = 'trajectory_msgs/msg/JointTrajectory', \
    'diagnostic_msgs/msg/DiagnosticArray'
_COMMAND = 'by `command_format`: JointState (effort), Float64MultiArray or JointTrajectory'
_CONTROL = f'{names.PLANNER_NODE}_control'
_URDF = ('at start-up (the planner: at configure), for task `urdf` without a URDF in '
         '`task_args` or `robot_description`; latched, as robot_state_publisher offers it')

TOPICS: dict[str, tuple[Topic, ...]] = {
    names.PLANNER_NODE: (
        Topic(names.STATE_TOPIC, _SUB, _JOINT_STATE, qos.STATE_SUBSCRIPTION_QOS,
              'every state, read by joint name; best effort, so that reliable and '
              'sensor-data publishers both match', _CONTROL),
        Topic(names.COMMAND_TOPIC, _PUB, _COMMAND, qos.COMMAND_QOS,
              "once per accepted state (stamped with the state's stamp); zero effort at "
              '20 Hz after `state_timeout` without a state; the safe output at deactivate',
              _CONTROL),
        Topic(names.COVARIANCE_TOPIC, _PUB, _ARRAY, qos.COMMAND_QOS,
              'with every command: nu x nu, row major, dims `rows`/`cols`', _CONTROL),
        Topic(names.POLICY_TOPIC, _PUB, _ARRAY, qos.POLICY_QOS,
              'after each replan (before `plan`; docs/policy.md), from the first plan of a '
              'start (solved from a received state) on; a first plan that took longer than '
              'a replan period is left to the replan due at once after it'),
        Topic(names.PLAN_TOPIC, _PUB, _TRAJECTORY, qos.PLAN_QOS,
              'after each replan: the posterior means, efforts on the actuated joints, at '
              'most `plan_points` points'),
        Topic(names.MARKERS_TOPIC, _PUB, 'visualization_msgs/msg/MarkerArray',
              qos.MARKERS_QOS, 'after each replan, while someone subscribes and the task '
              'has visual points (the pendulum, the cartpole; a URDF task\'s end-effector '
              'path, its 2-sigma ellipsoids and the active goal, in the URDF root frame)'),
        Topic(names.GOAL_POSE_TOPIC, _SUB, 'geometry_msgs/msg/PoseStamped', qos.GOAL_QOS,
              "a target of the task's end-effector frame (URDF tasks): position, and "
              'orientation unless the quaternion is all zero; `frame_id` the URDF root link '
              'or empty; from the next replan, warm-started; a bad one is refused '
              '(`rejected_goals`)'),
        Topic(names.GOAL_JOINTS_TOPIC, _SUB, _JOINT_STATE, qos.GOAL_QOS,
              "joint targets by name (every planned joint of a URDF task, the cartpole's "
              'cart), velocities optional; from the next replan; a bad one is refused'),
        Topic(names.DIAGNOSTICS_TOPIC, _PUB, _DIAGNOSTICS, qos.DIAGNOSTICS_QOS,
              f'status `{names.PLANNER_STATUS}` (hardware_id: the node\'s full name) every '
              '`diagnostics_period` s while configured; at once on a change of level, the '
              'first plan of an activation and at deactivate'),
        Topic(names.ROBOT_DESCRIPTION_TOPIC, _SUB, 'std_msgs/msg/String',
              qos.ROBOT_DESCRIPTION_QOS, _URDF, f'{names.PLANNER_NODE}_robot_description',
              optional=True),
        Topic(names.CLOCK_TOPIC, _SUB, 'rosgraph_msgs/msg/Clock', "rclpy's TimeSource",
              'with `use_sim_time`', optional=True),
        Topic('~/transition_event', _PUB, 'lifecycle_msgs/msg/TransitionEvent',
              "rcl_lifecycle's", 'after every lifecycle transition', optional=True),
    ),
    names.SIMULATOR_NODE: (
        Topic(names.STATE_TOPIC, _PUB, _JOINT_STATE, qos.STATE_QOS,
              "every step: the task's joints, positions and velocities, then its "
              'locked joints (at their positions, zero velocity)'),
        Topic(names.CLOCK_TOPIC, _PUB, 'rosgraph_msgs/msg/Clock', qos.CLOCK_QOS,
              'with `publish_clock`: every step, before the state (and while waiting for '
              'the planner)', optional=True),
        Topic(names.DIAGNOSTICS_TOPIC, _PUB, _DIAGNOSTICS, qos.DIAGNOSTICS_QOS,
              f'status `{names.SIMULATOR_STATUS}` (hardware_id `i2c_ros/<task>`) every '
              '`diagnostics_period` s; at once after a step that changes its level'),
        Topic(names.COMMAND_TOPIC, _SUB, _COMMAND, qos.PLANT_COMMAND_QOS,
              'held until the next one (zero after `command_timeout`); best effort, keep '
              'last 1: the newest command, never a retransmitted older one; every command '
              'is recorded by a reader of its own (reliable, keep last 200)'),
        Topic(names.POLICY_TOPIC, _SUB, _ARRAY, qos.POLICY_QOS,
              'recorded as received; executed with `control_source: policy`'),
        Topic(names.COVARIANCE_TOPIC, _SUB, _ARRAY, qos.RECORDER_QOS,
              'recorded only (with a `bag_path`)', optional=True),
        Topic(names.PLAN_TOPIC, _SUB, _TRAJECTORY, qos.RECORDER_QOS,
              'recorded only (with a `bag_path`)', optional=True),
        Topic(names.DIAGNOSTICS_TOPIC, _SUB, _DIAGNOSTICS, qos.RECORDER_QOS,
              "recorded only (with a `bag_path`): every node's statuses, its own included",
              optional=True),
        Topic(names.GOAL_POSE_TOPIC, _SUB, 'geometry_msgs/msg/PoseStamped', qos.RECORDER_QOS,
              "recorded only (with a `bag_path`): the planner's pose goals, for `i2c-ros "
              "analyze`'s per-goal figures", optional=True),
        Topic(names.GOAL_JOINTS_TOPIC, _SUB, _JOINT_STATE, qos.RECORDER_QOS,
              "recorded only (with a `bag_path`): the planner's joints goals",
              optional=True),
        Topic(names.ROBOT_MARKERS_TOPIC, _PUB, 'visualization_msgs/msg/MarkerArray',
              qos.MARKERS_QOS, 'URDF tasks, `robot_markers_rate` per second of plant time: '
              "the links (`LINE_LIST`) and joints (`SPHERE_LIST`) by forward kinematics in "
              'the URDF root frame; sent while someone subscribes, recorded with a '
              '`bag_path`', optional=True),
        Topic(names.ROBOT_DESCRIPTION_TOPIC, _SUB, 'std_msgs/msg/String',
              qos.ROBOT_DESCRIPTION_QOS, _URDF, f'{names.SIMULATOR_NODE}_robot_description',
              optional=True),
    ),
    names.EXECUTOR_NODE: (
        Topic(names.STATE_TOPIC, _SUB, _JOINT_STATE, qos.STATE_SUBSCRIPTION_QOS,
              'every state, read by joint name and checked as the planner checks it; '
              'answered at once'),
        Topic(names.COMMAND_TOPIC, _PUB, _COMMAND, qos.COMMAND_QOS,
              "once per accepted state while active (stamped with the state's stamp): the "
              "held policy's command, zero effort on a stale one, the `start_output` before "
              'the first; zero effort at 20 Hz after `state_timeout` without a state; the '
              'safe output at deactivate'),
        Topic(names.POLICY_TOPIC, _SUB, _ARRAY, qos.POLICY_QOS,
              "the planner's policy (docs/policy.md), held until the next accepted one"),
        Topic(names.DIAGNOSTICS_TOPIC, _PUB, _DIAGNOSTICS, qos.DIAGNOSTICS_QOS,
              f'status `{names.EXECUTOR_STATUS}` (hardware_id: the node\'s full name) every '
              '`diagnostics_period` s while configured; at once on a change of level'),
        Topic(names.ROBOT_DESCRIPTION_TOPIC, _SUB, 'std_msgs/msg/String',
              qos.ROBOT_DESCRIPTION_QOS, _URDF, f'{names.EXECUTOR_NODE}_robot_description',
              optional=True),
        Topic(names.CLOCK_TOPIC, _SUB, 'rosgraph_msgs/msg/Clock', "rclpy's TimeSource",
              'with `use_sim_time`', optional=True),
        Topic('~/transition_event', _PUB, 'lifecycle_msgs/msg/TransitionEvent',
              "rcl_lifecycle's", 'after every lifecycle transition', optional=True),
    ),
}
"""Every topic each node publishes or subscribes, besides ``/rosout`` and
``/parameter_events`` (every rclpy node's)."""


def overridable(node: str, topic: Topic) -> bool:
    """Whether ``topic``'s QoS takes ``qos_overrides.*`` parameters on ``node``."""
    return (topic.name, topic.entity) in qos.OVERRIDABLE[node]


def topic_table(node: str) -> str:
    """The node reference's table of ``node``'s topics (docs/nodes.md)."""
    rows = ['| topic | entity, message | QoS | `qos_overrides` | when |', '|---|---|---|---|---|']
    for t in TOPICS[node]:
        kind = f'`{t.type}`' if '/msg/' in t.type else t.type
        held = f' (node `{t.holder}`)' if t.holder else ''
        profile = t.qos if isinstance(t.qos, str) else qos.describe(t.qos)
        rows.append(f'| `{t.name}` | {t.entity}{held}, {kind} | {profile} | '
                    f"{'yes' if overridable(node, t) else 'no: fixed'} | {_cell(t.when)} |")
    return '\n'.join(rows)


def standard_parameters(node: str) -> str:
    """The standard ROS parameters a node also takes (sim time, QoS overrides)."""
    return ('use_sim_time (bool, default false, read-only): follow /clock (rclpy). '
            'qos_overrides.<topic>.<publisher|subscription>.<history|depth|reliability> '
            f'(read-only), with <topic> fully qualified, for {qos_topics(node)} only.')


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
    """The node reference's table of ``entries`` (docs/nodes.md)."""
    rows = ['| name | type | default | range or choices | applies | meaning |',
            '|---|---|---|---|---|---|']
    for e in entries:
        default = f'`{e.default}`' if e.default[:1] in ("'", '[') or e.default[:1].isdigit() \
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


__all__ = ['ENTRIES', 'TOPICS', 'Entry', 'Topic', 'entry', 'executor_entries', 'help_text',
           'markdown_table', 'overridable', 'planner_entries', 'print_help_if_asked', 'qos_topics',
           'simulator_entries', 'standard_parameters', 'topic_table', 'wants_help']
