"""The simulator node's parameters: declared with descriptors, read into :class:`Settings`.

Time: the plant steps every ``dt / time_scale`` of wall time (``time_scale`` 4 runs four
times faster than real time). With ``publish_clock`` the simulator publishes ``/clock``
(``rosgraph_msgs/Clock``) with the plant time, ``1 s + steps * dt``, before each state,
and stamps everything it sends and records (states, its statuses, the bag's log times,
the command timeout) in that time: nodes with ``use_sim_time`` follow it.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

from i2c_ros import names, tasks
from i2c_ros.layout import COMMAND_FORMATS
from i2c_ros.ros.parameters import declare_one

CLOCK_START_NS = 1_000_000_000
"""The plant time at step 0 on the simulator's own ``/clock``: 1 s, not 0, which ROS reads
as "unset" (rclpy before the first ``/clock``, tf2's "latest")."""


def default_bag_path(task: str, now: float | None = None) -> str:
    """Return ``bags/<task>-<UTC time YYYYmmddTHHMMSSZ>.mcap``."""
    stamp = time.strftime('%Y%m%dT%H%M%SZ', time.gmtime(time.time() if now is None else now))
    return f'bags/{task}-{stamp}.mcap'


def _float_range(low: float, high: float) -> list[FloatingPointRange]:
    return [FloatingPointRange(from_value=low, to_value=high, step=0.0)]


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


def declare(node: Any) -> Settings:
    """Declare the simulator's parameters on ``node``; raises ``ValueError`` for bad ones."""

    def parameter(name: str, default: Any, descriptor: ParameterDescriptor) -> Any:
        return declare_one(node, name, default, descriptor)

    name = parameter('task', 'pendulum', ParameterDescriptor(
        description='Task whose plant is simulated: a built-in (pendulum, cartpole), a '
                    'task plugin installed under the i2c_ros.tasks entry points, or '
                    'package.module:factory (method page section 7).', read_only=True))
    task_args = parameter('task_args', '', ParameterDescriptor(
        description="Keyword arguments of the task factory as YAML or JSON text "
                    "(e.g. '{horizon: 80}'); empty for none.", read_only=True))
    task = tasks.make(name, task_args)
    noise = parameter('process_noise', float(task.process_noise[0, 0]), ParameterDescriptor(
        description='Variance scale of the plant noise eta ~ N(0, process_noise I); '
                    "default the task's (the evaluation protocol's for the built-ins, "
                    "method section 8; a task's non-isotropic noise is kept while this "
                    'stays at its default).', floating_point_range=_float_range(0.0, 1.0)))
    seed = parameter('seed', 0, ParameterDescriptor(
        description='Seed of the plant noise generator.', read_only=True,
        integer_range=[IntegerRange(from_value=0, to_value=2 ** 31 - 1, step=1)]))
    parameter('real_time', True, ParameterDescriptor(
        description='Kept for older parameter files: the pace is time_scale (1: real time).',
        read_only=True))
    time_scale = parameter('time_scale', 1.0, ParameterDescriptor(
        description='Plant seconds per wall second: a step every dt / time_scale of wall '
                    'time (4: four times faster than real time).', read_only=True,
        floating_point_range=_float_range(0.01, 100.0)))
    publish_clock = parameter('publish_clock', False, ParameterDescriptor(
        description='Publish /clock (rosgraph_msgs/Clock) with the plant time, 1 s + '
                    'steps * dt, and stamp states, statuses and the bag in it; nodes with '
                    'use_sim_time follow it.', read_only=True))
    command_format = parameter('command_format', 'joint_state', ParameterDescriptor(
        description='Message of the command topic: joint_state (sensor_msgs/JointState '
                    'effort), float64_array (std_msgs/Float64MultiArray, actuated-joint '
                    'order) or joint_trajectory (trajectory_msgs/JointTrajectory: the first '
                    'point\'s efforts).', read_only=True))
    command_timeout = parameter('command_timeout', 0.5, ParameterDescriptor(
        description='Seconds after the last valid command at which the input drops to '
                    'zero; 0 holds the last command forever.',
        floating_point_range=_float_range(0.0, 3600.0)))
    bag_path = parameter('bag_path', default_bag_path(task.name), ParameterDescriptor(
        description="MCAP file to record to; '' disables recording.", read_only=True))
    initial = parameter('initial_state', [float(v) for v in task.x0], ParameterDescriptor(
        description='Initial plant state (task state order); default the task x0.',
        read_only=True))
    wait = parameter('wait_for_planner', False, ParameterDescriptor(
        description='Hold the plant at its initial state until a planner is matched (a '
                    'subscriber on state and a publisher on command), so that DDS discovery '
                    'does not eat the start of a run.', read_only=True))
    diagnostics_period = parameter('diagnostics_period', 1.0, ParameterDescriptor(
        description='Seconds between simulator statuses on /diagnostics.', read_only=True,
        floating_point_range=_float_range(0.05, 60.0)))

    source = parameter(names.CONTROL_SOURCE, names.CONTROL_SOURCE_COMMAND, ParameterDescriptor(
        description="What drives the plant: 'command' holds the latest command (each state "
                    "answered by the planner), 'policy' executes the latest message of the "
                    "planner's policy topic at every plant step with the plant's own state "
                    '(docs/policy.md; the same input limits, zero effort when stale). '
                    'Settable at run time.'))
    policy_timeout = parameter(names.POLICY_TIMEOUT, 0.5, ParameterDescriptor(
        description='With control_source policy: seconds after its start stamp (the stamp '
                    'of the state it was solved from) at which a policy gives zero effort, '
                    'as does one past its last step; 0: its steps alone. Settable at run '
                    'time.', floating_point_range=_float_range(0.0, 3600.0)))
    future = parameter(names.POLICY_FUTURE_TOLERANCE, 0.02, ParameterDescriptor(
        description='Seconds that a policy\'s start stamp may lie ahead of the plant\'s '
                    'clock; a policy further ahead is refused (a bad stamp cannot take '
                    'control away). Settable at run time.',
        floating_point_range=_float_range(0.0, 60.0)))

    x0 = np.asarray(list(initial), dtype=float)
    if x0.shape != (task.nx,) or not np.all(np.isfinite(x0)):
        raise ValueError(f'parameter initial_state must hold {task.nx} finite values '
                         f'for {name}, not {list(initial)}')
    if command_format not in COMMAND_FORMATS:
        raise ValueError(f"parameter command_format must be one of {', '.join(COMMAND_FORMATS)}"
                         f', not {command_format!r}')
    reason = check_change(names.CONTROL_SOURCE, source)
    if reason:
        raise ValueError(f'parameter {reason}')
    return Settings(task=task, task_noise=np.asarray(task.process_noise, dtype=float),
                    process_noise=float(noise), seed=int(seed), time_scale=float(time_scale),
                    publish_clock=bool(publish_clock), command_format=str(command_format),
                    command_timeout=float(command_timeout), bag_path=str(bag_path), x0=x0,
                    wait_for_planner=bool(wait), diagnostics_period=float(diagnostics_period),
                    control_source=str(source), policy_timeout=float(policy_timeout),
                    policy_future_tolerance=float(future))


RUN_TIME = ('process_noise', 'command_timeout', names.CONTROL_SOURCE, names.POLICY_TIMEOUT,
            names.POLICY_FUTURE_TOLERANCE)
"""The parameters a running simulator takes (the others are read-only)."""


def check_change(name: str, value: Any) -> str | None:
    """Why a run-time value of ``name`` is refused (one line), or ``None``."""
    if name == names.CONTROL_SOURCE:
        if value not in names.CONTROL_SOURCES:
            return (f"{name} must be one of {', '.join(names.CONTROL_SOURCES)}, "
                    f'not {value!r}')
    elif name in RUN_TIME:
        if not isinstance(value, float) or not math.isfinite(value) or value < 0:
            return f'{name} must be a finite float >= 0'
    return None


__all__ = ['CLOCK_START_NS', 'RUN_TIME', 'Settings', 'check_change', 'declare',
           'default_bag_path']
