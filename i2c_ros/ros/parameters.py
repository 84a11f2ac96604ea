"""The planner node's ROS parameters, generated from :mod:`i2c_ros.solver.options`.

The solver and planner options (method sections 2-6) come from
:data:`~i2c_ros.solver.options.OPTIONS` with their defaults, ranges, choices and descriptions; the
node's own parameters (:data:`NODE`: the task, the replan timer, the published plan, the
state timeouts, the lifecycle start, the command format, the markers, the policy message and
the control thread's scheduling, the diagnostics period) and :data:`GOALS` (the goal
tolerances, the live cost weights, ``start_output``, ``effort_offset``) are declared here
the same way, as :class:`~i2c_ros.solver.options.Option` records; :data:`JOINT_NAMES` (a string
array, empty by default: the task's joint names) is declared by :func:`declare_arrays`.
:func:`declare` declares them with ``ParameterDescriptor`` (ranges as
``FloatingPointRange``/``IntegerRange``); :func:`validate` refuses bad values with a
reason, as the parameter services report it; :func:`planner_options` turns the node's
values into the :class:`~i2c_ros.solver.options.PlannerOptions` of its receding-horizon planner.
"""
from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType
from rclpy.parameter import Parameter

from i2c_ros.solver.options import OPTIONS, Option, PlannerOptions
from i2c_ros.wire.decode import COMMAND_FORMATS

AT_CONFIGURE = 'at the next configure (lifecycle cleanup, then configure)'

TASK_HELP = ('a built-in (pendulum, cartpole, double_pendulum, ur5_reach, ...), a task plugin '
             'installed under the i2c_ros.tasks entry points, or package.module:factory '
             '(method section 7)')
"""What a ``task`` parameter may name (both nodes)."""

TASK_SOURCE = (
    Option('task_args', '', 'Keyword arguments of the task factory, as YAML or JSON text '
           "(e.g. '{horizon: 80}'); empty for none.", read_only=True),
    Option('robot_description', '', 'The robot as URDF text (what robot_state_publisher '
           'publishes on robot_description), for the URDF tasks (urdf, ur5_reach, '
           "double_pendulum): passed to the task as its urdf argument. Empty: the task's "
           'own robot, or for task urdf without urdf/robot in task_args the latched '
           'robot_description topic (i2c_ros/ros/robot_description.py).', read_only=True),
    Option('robot_description_timeout', 10.0, 'Seconds the node waits at start-up '
           '(configure) for the robot_description topic (task urdf without a URDF given).',
           0.1, 3600.0, read_only=True),
)
"""What both nodes build their task from, besides ``task``: declared the same in both."""

NODE = (
    Option('task', 'pendulum', 'The task the planner controls: ' + TASK_HELP
           + '. Loaded once at start-up.', read_only=True),
    *TASK_SOURCE,
    Option('replan_rate', 20.0, 'Replanning timer rate in Hz.', 0.5, 500.0),
    Option('replan_trigger', 'timer', "What starts a replan: the timer at replan_rate, or "
           "'state': a new state, polled at 4 x replan_rate and replanned at most at "
           "replan_rate (starts at most a quarter period after the state).",
           choices=('timer', 'state')),
    Option('plan_points', 101, 'Most points of a published plan (every k-th step is sent); '
           '0 sends every step.', 0, 100000),
    Option('state_timeout', 0.5, 'Seconds without a state before commands go to zero effort.',
           0.01, 60.0),
    Option('max_state_age', 1.0, 'States stamped more than this many seconds before the '
           'receive time (node clock: ROS time, sim time with use_sim_time) are refused.',
           0.001, 60.0),
    Option('autostart', True, 'Configure and activate at start-up (as a plain node); false: '
           'stay unconfigured until a lifecycle manager calls ~/change_state.',
           read_only=True),
    Option('command_format', 'joint_state', 'Message of the command topic: joint_state '
           '(sensor_msgs/JointState effort), float64_array (std_msgs/Float64MultiArray in '
           'the actuated-joint order, as effort_controllers/JointGroupEffortController reads '
           'on ~/commands: remap command there) or joint_trajectory '
           '(trajectory_msgs/JointTrajectory: the command, then the plan ahead, with '
           'efforts, positions and velocities).', choices=COMMAND_FORMATS,
           applies=AT_CONFIGURE),
    Option('command_points', 1, 'Points of a joint_trajectory command: the command now, '
           'then the plan one dt apart.', 1, 1000, applies=AT_CONFIGURE),
    Option('inactive_output', 'zero', 'What deactivate sends once on command before the '
           'commands stop: zero (zero effort) or hold (the last command again, which a '
           'controller keeps).', choices=('zero', 'hold'), applies='at once'),
    Option('frame_id', 'world', 'Frame of the plan_markers (the task\'s visual points).',
           applies='at the next replan'),
    Option('policy_steps', -1, 'Steps of the plan in each message on the policy topic '
           '(std_msgs/Float64MultiArray after every replan: feed-forward, gains, nominal '
           'state, covariances, gate; docs/policy.md), from the step of the state it was '
           'solved from; -1: what the plant may execute before the next policy (a late one '
           'included), 4 ceil(1 / (replan_rate dt)) + 4 steps; 0 sends the whole horizon. '
           'A plant-side executor holds a message for its steps only.', -1, 100000),
    Option('policy_dtype', 'float32', 'How the per-step values of the policy messages '
           'travel: float32 (format version 2, two values per float64 of the message, half '
           'the bytes) or float64 (version 1, exact); the header is float64 either way.',
           choices=('float32', 'float64')),
    Option('realtime_priority', 50, 'SCHED_FIFO priority (1-99) that the state-to-command '
           'thread asks for at start-up, as ros2_control\'s controller_manager does for its '
           'loop; 0: normal scheduling. Where the OS refuses it (no CAP_SYS_NICE nor an '
           'rtprio limit), one warning and normal scheduling.', 0, 99, read_only=True),
    Option('diagnostics_period', 1.0, 'Seconds of wall time between planner statuses on '
           '/diagnostics (ROS convention: about 1 Hz); a change of level (OK, WARN, ERROR) '
           'is sent at once.', 0.05, 60.0, read_only=True),
)
"""The node's own parameters: not options of the solver or the planner."""

TASK_WEIGHT = -1.0
"""The value of a cost weight parameter that stands for the task's own weight."""

WEIGHT_HELP = {
    'position_weight': "the end-effector point's squared distance from its target (per m^2)",
    'orientation_weight': "the frame's orientation error (vec(R - R*)/sqrt(2), squared); "
                          'counts only under a goal with an orientation, on a task built '
                          'with the orientation feature (task_args orientation_weight or '
                          'target_orientation)',
    'joint_weight': 'each joint position error from the posture target (per rad^2 or m^2)',
    'velocity_weight': 'each joint velocity (per (rad/s)^2 or (m/s)^2)',
    'torque_weight': 'each input relative to its limit, (u - u*)^2 / u_max^2',
    'terminal_scale': 'the factor of the state terms at the last step',
}
"""The live cost weights of a URDF task (:mod:`i2c_ros.tasks.weights`), by parameter name."""

WEIGHTS = tuple(
    Option(name, TASK_WEIGHT, f'Cost weight of {text} (URDF tasks; method section 1). '
           f"-1: the task's own (its task_args or its default); otherwise >= 0. Applied "
           'through new cost matrices, the compiled model unchanged, warm-started; on a '
           'task without named weights (pendulum, cartpole) a value other than -1 is '
           'refused.', TASK_WEIGHT, 1e12)
    for name, text in WEIGHT_HELP.items())
"""The cost weights as parameters (:data:`TASK_WEIGHT`: the task's)."""

START_OUTPUTS = ('none', 'hold', 'gravity')
EFFORT_OFFSETS = ('none', 'gravity')

GOALS = (
    Option('goal_tolerance_m', 0.005, 'A goal counts as reached (goal_reached in the status) '
           'when the end-effector point is within this many metres of a pose goal, or every '
           'prismatic joint of a joints goal within this of its target.', 0.0, 100.0,
           applies='at once'),
    Option('goal_tolerance_rad', 0.05, 'A goal counts as reached when the orientation of a '
           'pose goal with one, or every revolute joint of a joints goal, is within this '
           'many radians of its target.', 0.0, 3.2, applies='at once'),
    *WEIGHTS,
    Option('start_output', 'none', 'What a state gets before the first plan of a start '
           '(activation, or the first state after a state timeout) exists: that plan is '
           'solved from the newest received state (cold; warm-started from the warm-up '
           "plan where the state lies inside that plan's gate), never the warm-up plan "
           "from the task's q0 itself. none: no command; hold: a zero-velocity hold of the "
           "first state's position through an LQR feedback about it "
           "(i2c_ros/planner/start.py); gravity: the static gravity torque at each state's "
           'position (URDF tasks).',
           choices=START_OUTPUTS,
           applies='at the next start'),
    Option('effort_offset', 'none', "Subtracted from every effort the planner sends in "
           "answer to a state (the plan's command, its points ahead and the start output): "
           'none, for a driver that applies the effort as it is (effort_controllers/'
           "JointGroupEffortController, the simulator); gravity: the model's static gravity "
           "torque at the state's position (at each planned state for a joint_trajectory's "
           "points ahead), for a driver that compensates gravity itself (Franka's "
           'franka_ros2 torque command interface). URDF tasks only. The zero effort after a '
           "state timeout and deactivate's output are sent as they are (the driver's zero).",
           choices=EFFORT_OFFSETS, applies=AT_CONFIGURE),
)
"""The parameters of goals, cost weights and the start (:mod:`i2c_ros.ros.task_settings`)."""

OFFLINE_ONLY = ('smooth_terminal', 'covariance_control')
"""Solver options the node does not declare: an ablation, and covariance control (the
node's tasks have no covariance target)."""

PLANNER = NODE[:4] + tuple(o for o in OPTIONS.values() if o.name not in OFFLINE_ONLY) \
    + NODE[4:] + GOALS
BY_NAME = {s.name: s for s in PLANNER}

JOINT_NAMES = 'joint_names'
"""String array: the wire names of the task's joints, in the task's order, as a robot's
``/joint_states`` names them (the commands name the actuated joints the same way); empty
(the default): the task's joint names."""

JOINT_NAMES_HELP = ("Names of the task's joints in the state JointState (a robot's "
                    '/joint_states may hold other joints, in any order) and in the commands, '
                    "in the task's joint order; empty (the default): the task's names. "
                    'Applies ' + AT_CONFIGURE + '.')


def declare_arrays(node: Any) -> dict[str, Any]:
    """Declare :data:`JOINT_NAMES` on ``node``; returns its names (``None``: the task's).

    The default is a typed empty string array, so that every parameter has a value (``ros2
    param dump`` and a recorder's ``get_parameters`` fail on an unset one). rclpy infers
    the type of a default from the value, and an empty list reads as a byte array; so the
    parameter is declared by type and then given the empty string array. An empty array in
    a parameter file or on the command line arrives unset and gets the same default.
    """
    param = node.declare_parameter(JOINT_NAMES, Parameter.Type.STRING_ARRAY,
                                   ParameterDescriptor(name=JOINT_NAMES,
                                                       description=JOINT_NAMES_HELP))
    if param.value is None:
        node.set_parameters([Parameter(JOINT_NAMES, Parameter.Type.STRING_ARRAY, [])])
    return {JOINT_NAMES: joint_names(node.get_parameter(JOINT_NAMES).value)}


def joint_names(value: Any) -> list[str] | None:
    """The wire names a :data:`JOINT_NAMES` value gives: ``None`` (the task's) when empty."""
    return list(value) if value else None


_TYPES = {bool: ParameterType.PARAMETER_BOOL, int: ParameterType.PARAMETER_INTEGER,
          float: ParameterType.PARAMETER_DOUBLE, str: ParameterType.PARAMETER_STRING}


def parameter_type(spec: Option) -> int:
    """The ROS parameter type of the default."""
    return _TYPES[spec.kind]


def descriptor(spec: Option, array: bool = False) -> ParameterDescriptor:
    """The descriptor shown by ``ros2 param describe`` (``array``: a double array)."""
    text = spec.help() + (' Read-only.' if spec.read_only else f' Applies {spec.applies}.')
    kind = ParameterType.PARAMETER_DOUBLE_ARRAY if array else parameter_type(spec)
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


_TYPE_NAMES = {bool: 'true or false', int: 'an integer', float: 'a number',
               str: 'a string'}


def declare_one(node: Any, name: str, default: Any, desc: ParameterDescriptor) -> Any:
    """Declare one parameter; returns its value. Raises ``ValueError`` with one line.

    An integer given for a double parameter (``-p replan_rate:=30``, as people type it) is
    taken as the double; a value of the wrong type or out of range is refused with the
    parameter's name and reason instead of rclpy's exception.
    """
    from rclpy.exceptions import ParameterException

    given = getattr(node, '_parameter_overrides', {}).get(name)
    typed = given.value if given is not None else default
    if isinstance(default, float) and given is not None \
            and given.type_ == Parameter.Type.INTEGER:
        given = Parameter(name, Parameter.Type.DOUBLE, float(given.value))
        node._parameter_overrides[name] = given
    try:
        return node.declare_parameter(name, default, desc).value
    except ParameterException as error:
        ranges = list(desc.floating_point_range) + list(desc.integer_range)
        kind = type(default)
        if given is not None and kind in _TYPE_NAMES and type(given.value) is not kind:
            reason = f'must be {_TYPE_NAMES[kind]}'
        elif ranges:
            reason = f'must be in [{ranges[0].from_value}, {ranges[0].to_value}]'
        else:
            reason = str(error).splitlines()[0]
        raise ValueError(f'parameter {name}: {typed!r} refused: {reason}') from None


def accept_integers_for_doubles(node: Any) -> None:
    """Take an integer set through the parameter services for a double parameter.

    ``ros2 param set /planner_node replan_rate 30`` sends an integer; rclpy refuses it for
    a double parameter. A pre-set callback turns it into the double before rclpy's check.
    """
    def convert(params: list[Parameter]) -> list[Parameter]:
        out = []
        for p in params:
            if p.type_ == Parameter.Type.INTEGER and node.has_parameter(p.name) \
                    and node.describe_parameter(p.name).type == ParameterType.PARAMETER_DOUBLE:
                p = Parameter(p.name, Parameter.Type.DOUBLE, float(p.value))
            out.append(p)
        return out

    node.add_pre_set_parameters_callback(convert)


def params_file_error(argv: Iterable[str]) -> str | None:
    """Why a ``--params-file`` of ``argv`` cannot be read (missing, not YAML), or ``None``.

    Checked before ``rclpy.init``, whose own failure prints an extra rcl error line.
    """
    import yaml

    args = list(argv)
    for i, arg in enumerate(args[:-1]):
        if arg != '--params-file':
            continue
        path = args[i + 1]
        try:
            with open(path, encoding='utf-8') as handle:
                yaml.safe_load(handle)
        except OSError as err:
            return f'cannot read the parameter file {path}: {err.strerror or err}'
        except yaml.YAMLError as err:
            first = str(err).splitlines()[0] if str(err) else type(err).__name__
            return f'the parameter file {path} is not YAML: {first}'
    return None


def init_error(error: BaseException) -> str:
    """One line for a failure of ``rclpy.init`` (a missing ``--params-file``, say)."""
    text = str(error).splitlines()[0] if str(error) else type(error).__name__
    return text.split(', at /')[0]


def declare(node: Any, specs: Iterable[Option] = PLANNER,
            overrides: Mapping[str, object] | None = None) -> dict[str, Any]:
    """Declare ``specs`` on ``node``; returns their current values by name (typed by ROS).

    Raises ``ValueError`` (one line) for a value the descriptor refuses.
    """
    overrides = overrides or {}
    values = {}
    for spec in specs:
        default = overrides.get(spec.name, spec.default)
        values[spec.name] = declare_one(node, spec.name, default, descriptor(spec))
        reason = spec.check(values[spec.name]) or weight_reason(spec.name, values[spec.name])
        if reason:
            raise ValueError(f'parameter {reason}')
    return values


def validate(changes: Mapping[str, object], specs: Mapping[str, Option] | None = None
             ) -> str | None:
    """The first reason a set of changes is refused, or ``None`` (``specs``: the planner's)."""
    for name, value in changes.items():
        if name == JOINT_NAMES and isinstance(value, (list, tuple)) and (
                not all(isinstance(v, str) and v for v in value)
                or len(set(value)) != len(value)):
            return f'{JOINT_NAMES} must be distinct non-empty names, got {list(value)}'

        spec = (BY_NAME if specs is None else specs).get(name)
        if spec is None:
            continue
        if spec.read_only:
            return f'{name} is read-only'
        reason = spec.check(value) or weight_reason(name, value)
        if reason:
            return reason
    return None


def weight_reason(name: str, value: object) -> str | None:
    """Why ``value`` is refused for the cost weight ``name`` (in ``(-1, 0)``), or ``None``.

    The descriptor's range admits ``[-1, 1e12]``; of the negative values only
    :data:`TASK_WEIGHT` (the task's) has a meaning.
    """
    if name not in WEIGHT_HELP or not isinstance(value, (int, float)) \
            or isinstance(value, bool) or value >= 0.0 or value == TASK_WEIGHT:
        return None
    return f"{name} must be >= 0, or {TASK_WEIGHT:g} for the task's, got {value}"


def planner_options(values: Mapping[str, object]) -> PlannerOptions:
    """The planner's options from the node's parameter values (the node's own are left out).

    Raises :class:`~i2c_ros.solver.options.OptionsError` (a ``ValueError``) for a bad value.
    """
    return PlannerOptions.from_mapping({k: v for k, v in values.items() if k in OPTIONS})
