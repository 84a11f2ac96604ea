"""The executor node's parameters: one declaration (:data:`EXECUTOR`), read into settings.

Each parameter is an :class:`~i2c_ros.solver.options.Option` record, as the planner's
(:mod:`i2c_ros.ros.parameters`) and the simulator's
(:mod:`i2c_ros.ros.simulator_parameters`) are; ``executor_node --help`` and docs/nodes.md's
table are generated from the same records (:mod:`i2c_ros.ros.parameter_help`). The task is
named and built as the planner's is (``task``, ``task_args``, ``robot_description``), the
state is read by ``joint_names`` as the planner reads it, and the safe outputs
(``start_output``, ``inactive_output``) are the planner's choices.
"""
from __future__ import annotations

from i2c_ros.ros import parameters
from i2c_ros.solver.options import Option
from i2c_ros.wire import names
from i2c_ros.wire.decode import COMMAND_FORMATS

EXECUTOR = (
    Option('task', 'pendulum', "The task whose planner's policy is executed: "
           + parameters.TASK_HELP + '. Loaded at configure; its dimensions and input limits '
           'are those of the plant.', read_only=True),
    *parameters.TASK_SOURCE,
    Option('command_format', 'joint_state', 'Message of the command topic, as the '
           "planner's: joint_state (sensor_msgs/JointState effort), float64_array "
           '(std_msgs/Float64MultiArray in the actuated-joint order, as '
           'effort_controllers/JointGroupEffortController reads it) or joint_trajectory '
           "(trajectory_msgs/JointTrajectory: one point, the command's efforts, the state's "
           'positions and velocities).', choices=COMMAND_FORMATS, read_only=True),
    Option(names.POLICY_TIMEOUT, 0.5, 'Seconds after its start stamp (the stamp of the state '
           'it was solved from) at which a policy gives zero effort, as does one past its '
           'last step; 0: its steps alone.', 0.0, 3600.0, read_only=True),
    Option(names.POLICY_FUTURE_TOLERANCE, 0.02, "Seconds that a policy's start stamp may lie "
           "ahead of this node's clock; a policy further ahead is refused.", 0.0, 60.0,
           read_only=True),
    Option('state_timeout', 0.5, 'Seconds without a state before zero effort is commanded '
           '(at 20 Hz, until a state arrives).', 0.01, 60.0, read_only=True),
    Option('max_state_age', 1.0, 'States stamped more than this many seconds before the '
           'receive time (node clock: ROS time, sim time with use_sim_time) are refused.',
           0.001, 60.0, read_only=True),
    Option('start_output', 'none', "What a state gets before the first policy is held, as "
           "the planner's: none (no command), hold (an LQR hold of the first state's "
           'position) or gravity (the static gravity torque; URDF tasks).',
           choices=parameters.START_OUTPUTS, read_only=True),
    Option('inactive_output', 'zero', 'What deactivate sends once on command before the '
           'commands stop: zero (zero effort) or hold (the last command again).',
           choices=('zero', 'hold'), read_only=True),
    Option('autostart', True, 'Configure and activate at start-up (as a plain node); false: '
           'stay unconfigured until a lifecycle manager calls ~/change_state.',
           read_only=True),
    Option(names.REALTIME_PRIORITY, 50, 'SCHED_FIFO priority (1-99) that the spinning thread '
           'asks for at start-up; 0: normal scheduling. Where the OS refuses it, one warning '
           'and normal scheduling.', 0, 99, read_only=True),
    Option('diagnostics_period', 1.0, 'Seconds of wall time between executor statuses on '
           '/diagnostics; a change of level is sent at once.', 0.05, 60.0, read_only=True),
)
"""Every parameter of ``executor_node`` besides ``joint_names``, ``use_sim_time`` and the QoS
overrides."""

BY_NAME = {o.name: o for o in EXECUTOR}

__all__ = ['BY_NAME', 'EXECUTOR']
