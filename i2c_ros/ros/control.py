"""The planner's state-to-command path: its own node, spun by its own executor thread.

:class:`ControlSide` owns ``<planner>_control`` (a plain node in the planner's namespace,
without parameter services or ``rosout``): the ``state`` subscription, ``command`` (in the
configured :data:`~i2c_ros.wire.decode.COMMAND_FORMATS`) and ``command_covariance``. Each state
is read by joint name (:func:`~i2c_ros.wire.decode.state_from_msg`), checked (finite; its stamp
trusted by the rule of :mod:`i2c_ros.wire.stamps`: set, not older than ``max_state_age`` and not
ahead of the node clock by more than :func:`~i2c_ros.wire.stamps.future_tolerance` of
``state_timeout``, under sim time by ``state_timeout`` itself: the node's ``/clock`` is
updated on the planning thread and lags the plant's stamps by its delay times the time
scale; no stamp can then hold control for longer than ``state_timeout``), newer than the
previous one) and answered at once from the current
plan; a bad one is refused with a throttled warning and a counter and changes nothing.
A plan answers only the states of the start it was solved in: until the planning side has
solved the first plan of a start from a received state (activation, or the first state
after a state timeout), states get the ``start_output``
(:class:`~i2c_ros.ros.task_settings.StartOutput`: none, a hold, gravity; counted as
``start_commands``), never a command of the warm-up plan solved from the task's ``q0``.
With ``effort_offset`` gravity, the model's gravity torque at the state is subtracted from
every effort sent for it (:class:`~i2c_ros.ros.task_settings.EffortOffset`).
Its wait set holds one subscription, so a state is not held up behind the planning side's
timers, services and replans (docs/design.md). Time is the planning node's clock (ROS
time: sim time under ``use_sim_time``), read here without a ``/clock`` subscription of
its own.

Only while :attr:`active` does a state get a command; :meth:`publish_safe` sends the
lifecycle's safe output (zero effort or the last command again). :func:`spin_control` is
the control thread's loop.
"""
from __future__ import annotations

import threading
import time
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import rclpy
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.clock import Clock, ROSClock
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from i2c_ros.planner.receding_horizon import Plan, RecedingHorizon
from i2c_ros.ros.conversions import (
    COMMAND_TYPES,
    command_to_array,
    command_to_msg,
    command_to_trajectory,
    covariance_to_msg,
)
from i2c_ros.ros.latency import LatencyHistogram
from i2c_ros.ros.lifecycle_support import Deferred
from i2c_ros.ros.qos import COMMAND_QOS, STATE_SUBSCRIPTION_QOS, declare_overrides
from i2c_ros.ros.realtime import request_fifo
from i2c_ros.ros.task_settings import EffortOffset, StartOutput
from i2c_ros.tasks import Task
from i2c_ros.wire import names
from i2c_ros.wire.decode import MessageError, command_joints, stamp_to_ns, state_from_msg
from i2c_ros.wire.stamps import StampOrder, future_tolerance, untrusted

Warn = Callable[[str, str], None]


class ControlSide:
    """The control node of a configured planner (module docstring).

    ``owner``: the planning node (its name, namespace, clock; the QoS override parameters
    are declared on it). ``values``: the node's parameter values (read live for
    ``max_state_age``). ``counters``: the planner's counters, updated here.
    """

    def __init__(self, owner: Node, task: Task, planner: RecedingHorizon,
                 values: Mapping[str, Any], joints: list[str] | None,
                 counters: dict[str, int], warn: Warn) -> None:
        self.task, self.planner, self.values = task, planner, values
        self.counters, self._warn = counters, warn
        self.clock: Clock = owner.get_clock()
        self.format = str(values['command_format'])
        self.points = int(values['command_points'])
        self.joints = joints
        self.command_names = command_joints(task, joints)
        n = len(task.joint_names)
        self._actuated_index = [task.joint_names.index(j) for j in task.actuated_joints
                                if j in task.joint_names]
        if len(self._actuated_index) != task.nu:
            self._actuated_index = []
        self._n = n
        self.node = Node(f'{owner.get_name()}_control', namespace=owner.get_namespace(),
                         context=owner.context, start_parameter_services=False,
                         enable_rosout=False)
        topics = {t: self.node.resolve_topic_name(t) for t in
                  (names.STATE_TOPIC, names.COMMAND_TOPIC, names.COVARIANCE_TOPIC)}
        state_qos = declare_overrides(owner, 'subscription', topics[names.STATE_TOPIC],
                                      STATE_SUBSCRIPTION_QOS)
        command_qos = declare_overrides(owner, 'publisher', topics[names.COMMAND_TOPIC],
                                        COMMAND_QOS)
        cov_qos = declare_overrides(owner, 'publisher', topics[names.COVARIANCE_TOPIC],
                                    COMMAND_QOS)
        self.pub_command = self.node.create_publisher(COMMAND_TYPES[self.format],
                                                      names.COMMAND_TOPIC, command_qos)
        self.pub_cov = self.node.create_publisher(Float64MultiArray, names.COVARIANCE_TOPIC,
                                                  cov_qos)
        on_state: Any = self._on_state  # rclpy calls a two-argument callback with the info
        self.node.create_subscription(JointState, names.STATE_TOPIC, on_state, state_qos,
                                      callback_group=MutuallyExclusiveCallbackGroup())
        self.active = False
        self.stale_plan: Plan | None = None
        self.latency_ms = LatencyHistogram()
        """Command latency over the run: state received (DDS timestamp) -> command published."""
        self.callback_ms = LatencyHistogram()
        """The state callback's own time, over the run."""
        self._order = StampOrder()
        self.last_state_ns = self.clock.now().nanoseconds
        self.newest: tuple[np.ndarray, int] | None = None
        self.timed_out = False
        self.last_inside = True
        self.start_output = StartOutput(task)
        self.start_output.prepare(str(values['start_output']))
        self.offset = EffortOffset(task, str(values['effort_offset']))
        self._last_u = np.zeros(task.nu)
        self._last_x: np.ndarray | None = None
        self._lock = threading.Lock()

    # ------------------------------------------------------------------ states

    def _on_state(self, msg: JointState, info: dict) -> None:
        started_ns = time.time_ns()
        received_ns = int(info['received_timestamp'])
        try:
            x = state_from_msg(self.task, msg, self.joints)
        except MessageError as err:
            return self.reject(str(err))
        stamp = stamp_to_ns(msg.header.stamp)
        now = self.clock.now().nanoseconds
        timeout = float(self.values['state_timeout'])
        sim_time = isinstance(self.clock, ROSClock) and self.clock.ros_time_is_active
        future = timeout if sim_time else future_tolerance(timeout)
        reason = (untrusted(stamp, now, float(self.values['max_state_age']), future)
                  or self._order.refuse(stamp, now, future))
        if reason:
            return self.reject(f'state {reason}')
        self._order.adopt(stamp)
        self.last_state_ns = now
        self.timed_out = False
        self.counters['states'] += 1
        self.newest = (x, stamp)
        if not self.active:
            return
        plan = self.planner.plan
        if plan is None or plan is self.stale_plan or plan.origin_ns is None:
            return self._start(x, stamp)
        self.start_output.reset()
        action = plan.act(x, stamp)
        u, cov = action.u, action.cov
        finite = bool(np.all(np.isfinite(u)) and np.all(np.isfinite(cov)))
        if not finite:  # the driver's zero: no offset
            self.counters['non_finite_commands'] += 1
            self._warn('nonfinite', 'policy gave a non-finite command; sending zero effort')
            u, cov = np.zeros(self.task.nu), np.zeros((self.task.nu, self.task.nu))
        self.publish(u, cov, stamp, x, plan, offset=finite)
        done_ns = time.time_ns()
        self.latency_ms.add((done_ns - received_ns) * 1e-6)
        self.callback_ms.add((done_ns - started_ns) * 1e-6)
        self.counters['commands'] += 1
        self.last_inside = action.inside

    def _start(self, x: np.ndarray, stamp: int) -> None:
        """Answer a state before the first plan of this start: the ``start_output``."""
        mode = str(self.values['start_output'])
        try:
            u = self.start_output(mode, x)
        except (ValueError, np.linalg.LinAlgError) as err:
            return self._warn('start', f'start_output {mode} failed: {err}; no command '
                              'until the first plan')
        if u is None:
            return
        if not np.all(np.isfinite(u)):
            self.counters['non_finite_commands'] += 1
            return self._warn('nonfinite', f'start_output {mode} is not finite; no command')
        self.publish(u, np.zeros((self.task.nu, self.task.nu)), stamp, x, None, offset=True)
        self.counters['start_commands'] += 1

    @property
    def last_stamp(self) -> int:
        """The stamp of the last accepted state (-1: none yet)."""
        return self._order.last_ns

    def reject(self, reason: str) -> None:
        """Count a refused state and warn (throttled) with the reason."""
        self.counters['rejected_states'] += 1
        self._warn('reject', f'refused a state: {reason} '
                   f"({self.counters['rejected_states']} refused so far)")

    # ------------------------------------------------------------------ commands

    def _joint_values(self, x: np.ndarray | None) -> tuple[Any, Any]:
        """Positions and velocities of the actuated joints in ``x`` (``None``: unknown)."""
        if x is None or not self._actuated_index:
            return None, None
        i = np.asarray(self._actuated_index)
        return x[i], x[self._n + i]

    def publish(self, u: np.ndarray, cov: np.ndarray, stamp: int, x: np.ndarray | None,
                plan: Plan | None, offset: bool = False) -> None:
        """Publish the command ``u`` (and ``cov``) for the state ``x`` stamped ``stamp``.

        ``offset``: subtract the ``effort_offset`` at ``x`` (and at the planned states of
        the points ahead); the command is remembered as sent, for ``publish_safe``.
        """
        if offset and x is not None:
            u = u - self.offset(x)
        with self._lock:
            self._last_u, self._last_x = u, x
            self.counters['published_commands'] += 1
        if self.format == 'joint_state':
            self.pub_command.publish(command_to_msg(self.task, u, stamp, self.command_names))
        elif self.format == 'float64_array':
            self.pub_command.publish(command_to_array(u))
        else:
            efforts, positions, velocities = [u], [], []
            pos, vel = self._joint_values(x)
            positions.append(pos)
            velocities.append(vel)
            if plan is not None and self.points > 1:
                sol, first = plan.solution, plan.index(stamp)
                for k in range(1, self.points):
                    t = first + k
                    if t >= sol.input_mean.shape[0]:
                        break
                    ahead = self.task.clip(sol.input_mean[t])
                    efforts.append(ahead - self.offset(sol.state_mean[t]) if offset else ahead)
                    pos, vel = self._joint_values(sol.state_mean[t])
                    positions.append(pos)
                    velocities.append(vel)
            known = positions[0] is not None
            self.pub_command.publish(command_to_trajectory(
                self.command_names, efforts, stamp, self.task.dt,
                positions if known else None, velocities if known else None))
        self.pub_cov.publish(covariance_to_msg(cov))

    def check_timeout(self) -> tuple[float, bool] | None:
        """After ``state_timeout`` without a state: zero effort, the plan stale.

        Returns ``(seconds without a state, whether the timeout is new)``, or ``None``
        within the timeout (or before any state). A new timeout makes the next plan a first
        plan (cold, from the next state; the start output until then).
        """
        if self.last_stamp < 0:
            return None
        now = self.clock.now().nanoseconds
        idle = (now - self.last_state_ns) * 1e-9
        if idle <= float(self.values['state_timeout']):
            return None
        new = not self.timed_out
        if new:
            self.timed_out = True
            self.planner.reset()
            self.stale_plan = self.planner.plan  # no command from it: wait for the new plan
            self.newest = None
        nu = self.task.nu
        self.publish(np.zeros(nu), np.zeros((nu, nu)), now, None, None)
        return idle, new

    def publish_safe(self, mode: str) -> None:
        """The safe output: zero effort (``zero``) or the last command again (``hold``).

        A ``joint_trajectory`` command holds the last state's positions at zero velocity.
        """
        nu = self.task.nu
        with self._lock:
            u = self._last_u if mode == 'hold' else np.zeros(nu)
            x = None if self._last_x is None else self._last_x.copy()
        if x is not None:
            x[self._n:] = 0.0
        self.publish(u, np.zeros((nu, nu)), self.clock.now().nanoseconds, x, None)

    def status_values(self, now_ns: int) -> dict[str, object]:
        """The control side's part of the planner status (``/diagnostics``).

        The joints a state is read for (``planned_joints``) and those it may carry besides
        (``locked_joints``, held at ``locked_positions``). The latencies are over every
        command of the run, not since the last status, so a status once a
        ``diagnostics_period`` loses none of them.
        """
        newest, latency, task = self.newest, self.latency_ms, self.task
        return {
            'lifecycle_state': 'active' if self.active else 'inactive',
            'planned_joints': list(task.joint_names),
            'locked_joints': list(task.locked_joints),
            'locked_positions': [float(p) for p in task.locked_positions],
            'command_format': self.format,
            'gate_inside': bool(self.last_inside),
            'state_age_ms': (now_ns - newest[1]) * 1e-6 if newest else float('nan'),
            names.COMMAND_LATENCY_MS_P50: latency.percentile(50),
            names.COMMAND_LATENCY_MS_P99: latency.percentile(99),
            names.COMMAND_LATENCY_MS_MAX: latency.max if latency.count else float('nan'),
            'command_callback_ms_p99': self.callback_ms.percentile(99),
        }

    def destroy(self) -> None:
        """Destroy the control node (its subscription and publishers)."""
        self.active = False
        self.node.destroy_node()


def spin_control(executor: SingleThreadedExecutor, stop: threading.Event, deferred: Deferred,
                 priority: int, logger: Any) -> None:
    """Spin the control executor until ``stop`` is set, running ``deferred`` in between.

    The control thread's loop. First asks for ``SCHED_FIFO`` at ``priority`` (0: not;
    :mod:`i2c_ros.ros.realtime`).
    """
    refused = request_fifo(priority)
    if priority and refused:
        logger.warning(f'control thread: SCHED_FIFO priority {priority} refused: {refused}; '
                       'normal scheduling (realtime_priority:=0 asks for none)')
    elif priority:
        logger.info(f'control thread: SCHED_FIFO priority {priority}')
    try:
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
            deferred.run()
    except ExternalShutdownException:
        pass


__all__ = ['ControlSide', 'spin_control']
