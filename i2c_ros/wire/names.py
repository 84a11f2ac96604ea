"""The names the nodes and the bag tools share: topics, metadata records, statuses and keys.

The planner and the simulator write these names (topics, ``/diagnostics`` statuses, MCAP
metadata records); the bag writer, reader, analysis, plots and replay read them back. A
name that both sides rely on is spelled here once. No ROS imports.
"""
from __future__ import annotations

# ---------------------------------------------------------------------------- nodes

PLANNER_NODE = 'planner_node'
"""The planner node's name (its parameter services are ``/planner_node/...``)."""

SIMULATOR_NODE = 'simulator_node'
"""The simulator node's name."""

# ---------------------------------------------------------------------------- topics

STATE_TOPIC = 'state'
"""``sensor_msgs/JointState`` from the simulator, every plant step."""

COMMAND_TOPIC = 'command'
"""``sensor_msgs/JointState`` effort from the planner, stamped with the state it answers."""

COVARIANCE_TOPIC = 'command_covariance'
"""``std_msgs/Float64MultiArray``: the planner's command covariance, row major."""

PLAN_TOPIC = 'plan'
"""``trajectory_msgs/JointTrajectory``: the planned posterior means, once per replan."""

DIAGNOSTICS_TOPIC = '/diagnostics'
"""``diagnostic_msgs/DiagnosticArray`` of both nodes (absolute, as ``diagnostic_updater``)."""

MARKERS_TOPIC = 'plan_markers'
"""``visualization_msgs/MarkerArray``: the plan's visual points and covariance ellipses."""

ROBOT_DESCRIPTION_TOPIC = 'robot_description'
"""``std_msgs/String``: the robot's URDF, latched (transient local), as robot_state_publisher
publishes it; relative, so a namespaced robot has its own."""

CLOCK_TOPIC = '/clock'
"""``rosgraph_msgs/Clock`` from the simulator with ``publish_clock`` (absolute, as ROS reads
it for ``use_sim_time``)."""

# ---------------------------------------------------------------------------- metadata records

PLANNER_PARAMETERS = 'i2c_ros.planner_parameters'
"""MCAP metadata record: the planner's parameters (name -> JSON text), for replay."""

SIMULATOR_PARAMETERS = 'i2c_ros.simulator_parameters'
"""MCAP metadata record: the simulator's parameters and run constants (JSON texts)."""

SIMULATOR_SUMMARY = 'i2c_ros.simulator_summary'
"""MCAP metadata record: the simulator's counters at close (JSON texts)."""

TASK_DT = 'task_dt'
"""Key of :data:`SIMULATOR_PARAMETERS`: the task's step ``dt`` in seconds."""

STEP_PERIOD = 'step_period'
"""Key of :data:`SIMULATOR_PARAMETERS`: stamp seconds between two simulator steps (wall
seconds, ``dt / time_scale``; on the simulator's own ``/clock``, ``dt``)."""

TASK = 'task'
"""Key of both parameter records and of the planner status: the task's name."""

# ---------------------------------------------------------------------------- statuses

PLANNER_STATUS = 'i2c_planner'
"""``DiagnosticStatus.name`` of the planner (a status whose name ends in it counts)."""

SIMULATOR_STATUS = 'simulator'
"""``DiagnosticStatus.name`` of the simulator (or ending in ``': simulator'``)."""

# Keys of the planner status (``DiagnosticStatus.values``, all strings).
SOLVE_MS = 'solve_ms'
SOLVE_MS_P50 = 'solve_ms_p50'
"""Solve time of a replan, the planner's own percentiles over every replan of the run (its
status goes out about once a second, ``solve_ms`` is the last replan's). The same name in
``i2c-ros analyze``."""
SOLVE_MS_P99 = 'solve_ms_p99'
SOLVE_MS_MAX = 'solve_ms_max'
ITERATIONS = 'iterations'
ALPHA = 'alpha'
EXPECTED_COST = 'expected_cost'
PLANNED_VIOLATION_MAX = 'planned_violation_max'
"""Planner status value: the newest plan's largest planned probability of violating a
joint's position or velocity limit over the horizon, the largest over the joints (0 for a
task without joint limits; :func:`i2c_ros.solver.limits.planned_violation`). ``i2c-ros
analyze`` reports the largest over the recorded statuses under the same name."""
GATE_INSIDE = 'gate_inside'
REPLANS = 'replans'
OVERRUNS = 'overruns'
REJECTED_STATES = 'rejected_states'
STATE_AGE_MS = 'state_age_ms'
COMMAND_LATENCY_MS_P50 = 'command_latency_ms_p50'
"""Command latency, the planner's own measure: state received (its DDS receive timestamp)
-> command published, in ms, over every command of the run. The same name in the planner
status, ``i2c-ros demo``, ``i2c-ros analyze`` and the report."""
COMMAND_LATENCY_MS_P99 = 'command_latency_ms_p99'
COMMAND_LATENCY_MS_MAX = 'command_latency_ms_max'
ROUND_TRIP_MS_P50 = 'round_trip_ms_p50'
"""Round trip, the bag's measure: a command's log time at the simulator minus the log time
of the state it answers (state published -> command received: two DDS hops, the planner
and the simulator's executor), in ms, over every command of the run. Computed by
``i2c-ros analyze``, the same name in the demo and the report."""
ROUND_TRIP_MS_P99 = 'round_trip_ms_p99'

PLANNER_COUNTERS = (REPLANS, OVERRUNS, REJECTED_STATES)
"""Planner status keys that hold running counts (the last value is the total)."""

PLANNER_KEYS = (TASK, SOLVE_MS, ITERATIONS, ALPHA, EXPECTED_COST, GATE_INSIDE, *PLANNER_COUNTERS,
                STATE_AGE_MS, COMMAND_LATENCY_MS_P50, COMMAND_LATENCY_MS_P99,
                COMMAND_LATENCY_MS_MAX, SOLVE_MS_P50, SOLVE_MS_P99, SOLVE_MS_MAX,
                PLANNED_VIOLATION_MAX)
"""Every planner status key the bag tools and the demo read (the planner sends them all)."""

# Keys of the simulator status.
REJECTED_COMMANDS = 'rejected_commands'

__all__ = ['ALPHA', 'CLOCK_TOPIC', 'COMMAND_LATENCY_MS_MAX', 'COMMAND_LATENCY_MS_P50',
           'COMMAND_LATENCY_MS_P99', 'ROUND_TRIP_MS_P50', 'ROUND_TRIP_MS_P99',
           'COMMAND_TOPIC', 'COVARIANCE_TOPIC', 'DIAGNOSTICS_TOPIC', 'EXPECTED_COST',
           'GATE_INSIDE', 'ITERATIONS', 'MARKERS_TOPIC', 'OVERRUNS', 'PLANNER_COUNTERS',
           'PLANNER_KEYS', 'PLANNER_NODE', 'PLANNER_PARAMETERS', 'PLANNER_STATUS', 'PLAN_TOPIC',
           'REJECTED_COMMANDS', 'REJECTED_STATES', 'REPLANS', 'SIMULATOR_NODE',
           'SIMULATOR_PARAMETERS', 'SIMULATOR_STATUS', 'SIMULATOR_SUMMARY', 'SOLVE_MS',
           'SOLVE_MS_MAX', 'SOLVE_MS_P50', 'SOLVE_MS_P99',
           'STATE_AGE_MS', 'STATE_TOPIC', 'STEP_PERIOD', 'TASK', 'TASK_DT']

# ---------------------------------------------------------------------------- the policy (appended)

POLICY_TOPIC = 'policy'
"""``std_msgs/Float64MultiArray``: the planner's policy after every replan (``docs/policy.md``,
:mod:`i2c_ros.wire.policy_message`)."""

CONTROL_SOURCE = 'control_source'
"""Simulator parameter: what drives the plant, :data:`CONTROL_SOURCES`."""

CONTROL_SOURCE_COMMAND = 'command'
"""``control_source``: hold the latest ``command`` (each state answered by the planner)."""

CONTROL_SOURCE_POLICY = 'policy'
"""``control_source``: execute the latest ``policy`` at every plant step
(:mod:`i2c_ros.execution.executor`)."""

CONTROL_SOURCES = (CONTROL_SOURCE_COMMAND, CONTROL_SOURCE_POLICY)
"""The choices of :data:`CONTROL_SOURCE`."""

POLICY_TIMEOUT = 'policy_timeout'
"""Simulator parameter (s): a policy older than this (from its start stamp) gives zero effort."""

POLICY_FUTURE_TOLERANCE = 'policy_future_tolerance'
"""Simulator parameter (s): how far ahead of the plant's clock a policy may start."""

POLICY_STEPS = 'policy_steps'
"""Planner parameter: steps of the plan sent in each ``policy`` message (0: the horizon)."""

RECORD_PLANS_EVERY = 'record_plans_every'
"""Simulator parameter: one ``plan`` and one ``policy`` message in this many is recorded."""

ACCEPTED_COMMANDS = 'accepted_commands'
"""Simulator counter: commands held (the others received are ``rejected_commands``)."""

# Keys of the simulator status in ``control_source: policy``: policies refused, plant steps
# at zero effort for want of a valid policy, the fraction inside the gate, the execution
# cost per step.
REJECTED_POLICIES = 'rejected_policies'
POLICY_STALE_STEPS = 'policy_stale_steps'
POLICY_GATE_INSIDE = 'policy_gate_inside'
POLICY_STEP_US = 'policy_step_us'

__all__ += ['CONTROL_SOURCE', 'CONTROL_SOURCES', 'CONTROL_SOURCE_COMMAND',
            'CONTROL_SOURCE_POLICY', 'POLICY_FUTURE_TOLERANCE', 'POLICY_GATE_INSIDE',
            'POLICY_STALE_STEPS', 'POLICY_STEPS', 'POLICY_STEP_US', 'POLICY_TIMEOUT',
            'POLICY_TOPIC', 'REJECTED_POLICIES']
__all__ += ['ACCEPTED_COMMANDS', 'RECORD_PLANS_EVERY']

__all__ += ['TOPIC_NAMES']
TOPIC_NAMES = 'topic_names'
"""Simulator parameter record: each topic's role (``state``, ``command``, ...) -> the
resolved name it was recorded under (namespaces and remaps applied)."""

__all__ += ['PLANT', 'ROS_PARAMETERS', 'RUN_CONSTANTS', 'is_ros_parameter']
ROS_PARAMETERS = ('use_sim_time', 'start_type_description_service')
"""Parameters rclpy declares on every node (besides the ``qos_overrides.*``): not ours."""

PLANT = 'plant'
"""Key of :data:`SIMULATOR_PARAMETERS`: the plant's engine, its version, timestep, substeps,
integrator and model hash (:meth:`i2c_ros.engines.plant.Plant.info`)."""

RUN_CONSTANTS = ('node', TASK_DT, STEP_PERIOD, TOPIC_NAMES, 'joint_names', 'actuated_joints',
                 'u_min', 'u_max', 'time_ns', PLANT)
"""Keys of :data:`SIMULATOR_PARAMETERS` that are the run's constants, not parameters
(:func:`i2c_ros.ros.simulator_record.parameter_record`)."""


def is_ros_parameter(name: str) -> bool:
    """Whether ``name`` is a parameter rclpy declares on every node, not one of ours."""
    return name in ROS_PARAMETERS or name.startswith('qos_overrides.')

# ---------------------------------------------------------------------------- policy mode, appended

APPLIED_INPUT_TOPIC = 'applied_input'
"""``sensor_msgs/JointState`` effort: the input the simulator applied from each state in
``control_source: policy``, stamped with that state's stamp (recorded in the bag, not
published); the bag analysis scores the run with it."""

POLICY_STEP_US_P99 = 'policy_step_us_p99'
"""Simulator status key: p99 of the plant-side execution cost per step, microseconds
(:data:`POLICY_STEP_US` is the median)."""

POLICY_STEP_CPU_US = 'policy_step_cpu_us_p50'
"""Simulator status key: median CPU time of the plant-side execution per step (the thread's,
without the time other processes held the core), microseconds."""

POLICY_AGE_MS_P50 = 'policy_age_ms_p50'
POLICY_AGE_MS_P99 = 'policy_age_ms_p99'
"""Simulator status keys: the age of the applied policy at application (the state's stamp
minus the policy's start stamp), ms."""

REALTIME_PRIORITY = 'realtime_priority'
"""Planner parameter: the ``SCHED_FIFO`` priority of its state-to-command thread (0: off)."""

__all__ += ['APPLIED_INPUT_TOPIC', 'POLICY_AGE_MS_P50', 'POLICY_AGE_MS_P99',
            'POLICY_STEP_CPU_US', 'POLICY_STEP_US_P99', 'REALTIME_PRIORITY']

GOAL_POSE_TOPIC = 'goal_pose'
"""Planner input, ``geometry_msgs/PoseStamped``: the target of the task's end-effector frame."""
GOAL_JOINTS_TOPIC = 'goal_joints'
"""Planner input, ``sensor_msgs/JointState``: joint-space targets by name."""
ROBOT_MARKERS_TOPIC = 'robot_markers'
"""Simulator output, ``visualization_msgs/MarkerArray``: the links from forward kinematics."""
REJECTED_GOALS = 'rejected_goals'
GOALS_ACCEPTED = 'goals'
GOAL = 'goal'
GOAL_ERROR_M = 'goal_error_m'
GOAL_ERROR_RAD = 'goal_error_rad'
GOAL_REACHED = 'goal_reached'
"""Planner status values: goals refused and taken, the active goal (text), its error (m or
rad of a joints goal's largest joint error, and rad of orientation) and whether it is
reached within ``goal_tolerance_m`` / ``goal_tolerance_rad``."""
GOAL_LATENCY_MS_P50 = 'goal_latency_ms_p50'
GOAL_LATENCY_MS_P99 = 'goal_latency_ms_p99'
"""Planner status values: a goal's arrival to the end of the first replan that used it."""
__all__ += ['GOAL_LATENCY_MS_P50', 'GOAL_LATENCY_MS_P99', 'PLANNED_VIOLATION_MAX']
__all__ += ['GOALS_ACCEPTED', 'GOAL', 'GOAL_ERROR_M', 'GOAL_ERROR_RAD', 'GOAL_JOINTS_TOPIC',
            'GOAL_POSE_TOPIC', 'GOAL_REACHED', 'REJECTED_GOALS', 'ROBOT_MARKERS_TOPIC']

# ------------------------------------------------------------------------ the executor (appended)

EXECUTOR_NODE = 'executor_node'
"""The plant-side policy executor's node name (:mod:`i2c_ros.ros.executor_node`)."""

EXECUTOR_STATUS = 'i2c_executor'
"""``DiagnosticStatus.name`` of the executor node (a status whose name ends in it counts)."""

EXECUTOR_LATENCY_MS_P50 = 'executor_latency_ms_p50'
"""The executor's command latency, state received (DDS timestamp) -> command published (ms),
over every command of the run, as ``i2c-ros demo`` reports it (in the executor's status it is
``command_latency_ms_p50``, the planner's name for the same measure)."""
EXECUTOR_LATENCY_MS_P99 = 'executor_latency_ms_p99'

__all__ += ['EXECUTOR_LATENCY_MS_P50', 'EXECUTOR_LATENCY_MS_P99', 'EXECUTOR_NODE',
            'EXECUTOR_STATUS']
