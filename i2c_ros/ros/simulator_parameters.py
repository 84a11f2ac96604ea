"""The simulator node's parameters: one declaration (:data:`SIMULATOR`), read into settings.

Each parameter is an :class:`~i2c_ros.solver.options.Option` record (default, range or choices,
description, read-only or when a change applies), as the planner's are
(:mod:`i2c_ros.ros.parameters`); ``simulator_node --help`` and docs/nodes.md's table are
generated from the same records (:mod:`i2c_ros.ros.parameter_help`). Defaults that depend
on the task (:data:`TASK_DEFAULTS`) are computed from it at start-up.

Time: the plant steps every ``dt / time_scale`` of wall time (``time_scale`` 4 runs four
times faster than real time). With ``publish_clock`` the simulator publishes ``/clock``
(``rosgraph_msgs/Clock``) with the plant time, ``1 s + steps * dt``, before each state,
and stamps everything it sends and records (states, its statuses, the bag's log times,
the command timeout) in that time: nodes with ``use_sim_time`` follow it.

Engine (:mod:`i2c_ros.engines.plant`): with ``engine: mujoco`` the task is built without
the mismatch scales, which go to the MuJoCo model instead (:attr:`Settings.mismatch`).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from i2c_ros import tasks
from i2c_ros.engines.mujoco_plant import INTEGRATORS
from i2c_ros.engines.plant import BUILTIN, ENGINES, MUJOCO
from i2c_ros.ros import parameters, robot_description
from i2c_ros.solver.options import Option
from i2c_ros.wire import names
from i2c_ros.wire.decode import COMMAND_FORMATS

CLOCK_START_NS = 1_000_000_000
"""The plant time at step 0 on the simulator's own ``/clock``: 1 s, not 0, which ROS reads
as "unset" (rclpy before the first ``/clock``, tf2's "latest")."""


def default_bag_path(task: str, now: float | None = None) -> str:
    """Return ``bags/<task>-<UTC time YYYYmmddTHHMMSSZ>.mcap``."""
    stamp = time.strftime('%Y%m%dT%H%M%SZ', time.gmtime(time.time() if now is None else now))
    return f'bags/{task}-{stamp}.mcap'


AT_ONCE = 'at once'
ENGINE = 'engine'
ROBOT_MARKERS_RATE = 'robot_markers_rate'

SIMULATOR = (
    Option('task', 'pendulum', 'Task whose plant is simulated: ' + parameters.TASK_HELP + '.',
           read_only=True),
    *parameters.TASK_SOURCE,
    Option('mass_scale', 1.0, "Model mismatch of the plant (URDF tasks, every task on "
           "engine mujoco): every body's mass "
           'and inertia x this factor; the planner keeps the nominal robot. 1: none.', 0.01,
           100.0, read_only=True),
    Option('damping_scale', 1.0, 'Model mismatch of the plant (URDF tasks, every task on '
           'engine mujoco): the joint '
           'damping x this factor. 1: none.', 0.01, 100.0, read_only=True),
    Option(ENGINE, BUILTIN, "The plant's physics: builtin (the task's own dynamics, the "
           "planner's model) or mujoco (the same robot in MuJoCo, an optional extra: a URDF "
           "task from the planner's URDF, the pendulum and cart-pole from shipped MJCF "
           'files; process noise as generalised forces; mass_scale and damping_scale '
           'scale its model, for every task).', choices=ENGINES, read_only=True),
    Option('mujoco_timestep', 0.0, 'engine mujoco: seconds per MuJoCo step, dividing the '
           "task's dt (dt / mujoco_timestep substeps per plant step); 0: the longest step of "
           'at most 2 ms that divides dt.', 0.0, 1.0, read_only=True),
    Option('mujoco_integrator', 'implicitfast', "engine mujoco: MuJoCo's integrator.",
           choices=INTEGRATORS, read_only=True),
    Option('process_noise', 0.0, 'Variance scale of the plant noise eta ~ N(0, '
           "process_noise I). The task's default is the evaluation protocol's for the "
           "built-ins (method section 8); a task's non-isotropic noise is kept while this "
           'stays at its default.', 0.0, 1.0, applies=AT_ONCE),
    Option('seed', 0, 'Seed of the plant noise generator.', 0, 2 ** 31 - 1, read_only=True),
    Option('initial_state', '', "Initial plant state: a list of numbers in the task's state "
           'order (positions, then velocities).', read_only=True),
    Option('time_scale', 1.0, 'Plant seconds per wall second: a step every dt / time_scale '
           'of wall time (4: four times faster than real time).', 0.01, 100.0,
           read_only=True),
    Option('publish_clock', False, 'Publish /clock (rosgraph_msgs/Clock) with the plant '
           'time, 1 s + steps * dt, and stamp states, statuses and the bag in it; nodes with '
           'use_sim_time follow it.', read_only=True),
    Option('command_format', 'joint_state', 'Message of the command topic: joint_state '
           '(sensor_msgs/JointState effort), float64_array (std_msgs/Float64MultiArray, '
           "actuated-joint order) or joint_trajectory (trajectory_msgs/JointTrajectory: the "
           "first point's efforts).", choices=COMMAND_FORMATS, read_only=True),
    Option('command_timeout', 0.5, 'Seconds after the last valid command at which the '
           'input drops to zero; 0 holds the last command forever.', 0.0, 3600.0,
           applies=AT_ONCE),
    Option('bag_path', '', "MCAP file to record to (numbered if it exists); '' disables "
           'recording.', read_only=True),
    Option(names.RECORD_PLANS_EVERY, 10, 'Record one plan and one policy message in this many '
           '(the first of each included), so that a bag of hours stays small; 1 records '
           "every one. Every state, command, command covariance, goal and status is "
           "recorded; the planner's /diagnostics count every replan.", 1, 1_000_000,
           read_only=True),
    Option('wait_for_planner', False, 'Hold the plant at its initial state until a planner '
           'is matched (a subscriber on state and a publisher on command; with publish_clock, '
           'every /clock reader), so that DDS '
           'discovery does not eat the start of a run; then record the parameters of '
           'planner_node in the same namespace.', read_only=True),
    Option('diagnostics_period', 1.0, 'Seconds of wall time between simulator statuses on '
           '/diagnostics (ROS convention: about 1 Hz); a change of level (OK, WARN) is sent '
           'at once.', 0.05, 60.0, read_only=True),
    Option(names.CONTROL_SOURCE, names.CONTROL_SOURCE_COMMAND, "What drives the plant: "
           "'command' holds the latest command (each state answered by the planner), 'policy' "
           "executes the latest message of the planner's policy topic at every plant step "
           'with the plant\'s own state (docs/policy.md; the same input limits, zero effort '
           'when stale).', choices=names.CONTROL_SOURCES, applies=AT_ONCE),
    Option(names.POLICY_TIMEOUT, 0.5, 'With control_source policy: seconds after its start '
           'stamp (the stamp of the state it was solved from) at which a policy gives zero '
           'effort, as does one past its last step; 0: its steps alone.', 0.0, 3600.0,
           applies=AT_ONCE),
    Option(names.POLICY_FUTURE_TOLERANCE, 0.02, "Seconds that a policy's start stamp may lie "
           "ahead of the plant's clock; a policy further ahead is refused (a bad stamp cannot "
           'take control away).', 0.0, 60.0, applies=AT_ONCE),
    Option(ROBOT_MARKERS_RATE, 10.0, 'URDF tasks: robot_markers (the links and joints by '
           'forward kinematics, in the URDF\'s root frame) per second of plant time, sent '
           'while someone subscribes and recorded in the bag; 0: none.', 0.0, 1000.0,
           applies=AT_ONCE),
    Option('real_time', True, 'Kept for older parameter files; no effect (the pace is '
           'time_scale).', read_only=True),
)
"""Every parameter of ``simulator_node`` (besides ``use_sim_time`` and the QoS overrides)."""

BY_NAME = {o.name: o for o in SIMULATOR}
ROBOT_END = 9
"""``SIMULATOR[:ROBOT_END]``: what the task and its plant are built from (declared first)."""
MISMATCH = ('mass_scale', 'damping_scale')

TASK_DEFAULTS = {
    'process_noise': ("the task's", lambda task: float(task.process_noise[0, 0])),
    'initial_state': ("the task's x0", lambda task: [float(v) for v in task.x0]),
    'bag_path': ('bags/<task>-<UTC>.mcap', lambda task: default_bag_path(task.name)),
}
"""Defaults that depend on the task: name -> (how help shows it, the default of a task)."""

ARRAYS = ('initial_state',)
"""Parameters declared as double arrays (their record's default is only a placeholder)."""


@dataclass
class Settings:
    """The simulator's parameter values (and the task they name)."""

    task: tasks.Task
    task_noise: np.ndarray
    process_noise: float
    seed: int
    time_scale: float
    publish_clock: bool
    command_format: str
    command_timeout: float
    bag_path: str
    x0: np.ndarray
    wait_for_planner: bool
    diagnostics_period: float
    control_source: str
    policy_timeout: float
    policy_future_tolerance: float
    robot_markers_rate: float
    record_plans_every: int
    engine: str = BUILTIN
    mujoco_timestep: float = 0.0
    mujoco_integrator: str = 'implicitfast'
    mismatch: dict[str, float] = field(default_factory=dict)
    """``mass_scale`` and ``damping_scale`` for the plant (engine mujoco; the built-in
    plant has them in its task)."""


def declare(node: Any) -> Settings:
    """Declare :data:`SIMULATOR` on ``node``; raises ``ValueError`` (one line) for bad ones."""
    first = parameters.declare(node, SIMULATOR[:ROBOT_END])
    name, task_args = str(first['task']), str(first['task_args'])
    mismatch = {k: float(first[k]) for k in MISMATCH}
    engine = str(first[ENGINE])
    task = robot_description.make_task(
        node, name, task_args, str(first['robot_description']),
        float(first['robot_description_timeout']), {} if engine == MUJOCO else mismatch)
    values = dict(first)
    for spec in SIMULATOR[ROBOT_END:]:
        default = TASK_DEFAULTS[spec.name][1](task) if spec.name in TASK_DEFAULTS \
            else spec.default
        if spec.name in ARRAYS:
            values[spec.name] = parameters.declare_one(node, spec.name, default,
                                                       parameters.descriptor(spec, array=True))
        else:
            values.update(parameters.declare(node, (spec,), {spec.name: default}))
    initial = values['initial_state']
    x0 = np.asarray(list(initial), dtype=float)
    if x0.shape != (task.nx,) or not np.all(np.isfinite(x0)):
        raise ValueError(f'parameter initial_state must hold {task.nx} finite values '
                         f'for {name}, not {list(initial)}')
    return Settings(task=task, task_noise=np.asarray(task.process_noise, dtype=float),
                    process_noise=float(values['process_noise']), seed=int(values['seed']),
                    time_scale=float(values['time_scale']),
                    publish_clock=bool(values['publish_clock']),
                    command_format=str(values['command_format']),
                    command_timeout=float(values['command_timeout']),
                    bag_path=str(values['bag_path']), x0=x0,
                    wait_for_planner=bool(values['wait_for_planner']),
                    diagnostics_period=float(values['diagnostics_period']),
                    control_source=str(values[names.CONTROL_SOURCE]),
                    policy_timeout=float(values[names.POLICY_TIMEOUT]),
                    policy_future_tolerance=float(values[names.POLICY_FUTURE_TOLERANCE]),
                    robot_markers_rate=float(values[ROBOT_MARKERS_RATE]),
                    record_plans_every=int(values[names.RECORD_PLANS_EVERY]), engine=engine,
                    mujoco_timestep=float(values['mujoco_timestep']),
                    mujoco_integrator=str(values['mujoco_integrator']),
                    mismatch=mismatch if engine == MUJOCO else {})


__all__ = ['ARRAYS', 'BY_NAME', 'CLOCK_START_NS', 'ENGINE', 'MISMATCH', 'ROBOT_MARKERS_RATE',
           'SIMULATOR', 'Settings', 'TASK_DEFAULTS', 'declare', 'default_bag_path']
