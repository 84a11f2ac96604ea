"""``executor_node``: the plant-side executor of the planner's ``policy`` for a real robot.

The planner solves; this node, in its own process beside the robot's driver, answers every
state at once with the executed policy, so that the state -> command path never waits for
a solve or for the planner's process (as a model-predictive controller's linear-feedback
stage sits beside its optimiser). It holds the latest ``policy`` message in the same
plant-side executor as the simulator's ``control_source: policy``
(:class:`~i2c_ros.ros.policy_source.PolicySource`, :mod:`i2c_ros.execution.executor`: the
policy's step for the state's stamp, ``u = k_t + K_t x`` inside the expert gate and the
input mean outside it, the input limits; method sections 2 and 4; the stamp rule, the
refusal of late, early or foreign policies, ``policy_timeout``), and publishes the command
on ``command`` in the chosen ``command_format``.

Each state (``state``, ``sensor_msgs/JointState`` read by joint name as the planner reads
it) is checked as the planner checks it (finite; stamp set, not older than
``max_state_age``, not ahead of the node clock, later than the previous one); a bad one is
refused with a throttled warning and ``rejected_states``. A good one is answered with:

- the held policy's command (``commands``);
- before the first policy, the planner's ``start_output`` (none: no command; hold; gravity;
  :class:`~i2c_ros.ros.task_settings.StartOutput`), counted in ``start_commands``;
- with a stale policy (past its steps or ``policy_timeout``) or a non-finite command, zero
  effort (``zero_commands``), as the planner's state timeout does.

After ``state_timeout`` without a state the node commands zero effort at 20 Hz (``timeouts``
counts the timeouts). Lifecycle as the planner's: *configure* builds the task and the
entities, *activate* starts answering (with no policy held: one from before is dropped),
*deactivate* sends ``inactive_output`` once and stops, *cleanup* destroys, *shutdown* ends
the process. Status ``i2c_executor`` on ``/diagnostics`` every ``diagnostics_period``: the
counters, the policy path's (:meth:`PolicySource.counters`) and the command latency, state
received (DDS timestamp) -> command published, p50/p99/max over every command of the run
(:class:`~i2c_ros.ros.latency.LatencyHistogram`), under the planner's names.
"""
from __future__ import annotations

import contextlib
import sys
import threading
import time
from collections.abc import Iterator
from functools import partial
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ClockType, ROSClock
from rclpy.executors import SingleThreadedExecutor
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from i2c_ros import tasks
from i2c_ros.execution.executor import NO_POLICY, OK
from i2c_ros.ros import executor_parameters, node_main, parameters, robot_description
from i2c_ros.ros.conversions import (
    COMMAND_TYPES,
    command_to_array,
    command_to_msg,
    command_to_trajectory,
    diagnostics_to_msg,
)
from i2c_ros.ros.latency import LatencyHistogram
from i2c_ros.ros.lifecycle_support import Deferred, deliver_responses, refuse_invalid_transitions
from i2c_ros.ros.node_main import Spin, StartError
from i2c_ros.ros.policy_source import PolicySource
from i2c_ros.ros.qos import (
    COMMAND_QOS,
    DIAGNOSTICS_QOS,
    OVERRIDES,
    POLICY_QOS,
    PUBLISHER,
    STATE_SUBSCRIPTION_QOS,
    SUBSCRIPTION,
    declare_overrides,
)
from i2c_ros.ros.realtime import request_fifo
from i2c_ros.ros.task_settings import StartOutput, start_reason
from i2c_ros.wire import names
from i2c_ros.wire.decode import MessageError, command_joints, stamp_to_ns, state_from_msg
from i2c_ros.wire.stamps import StampOrder, future_tolerance, untrusted

THROTTLE_S = 2.0
WATCHDOG_S = 0.05
EXECUTING = ('OK', 'executing the policy')
SUCCESS, FAILURE = TransitionCallbackReturn.SUCCESS, TransitionCallbackReturn.FAILURE
COUNTERS = ('states', 'commands', 'start_commands', 'zero_commands', 'rejected_states',
            'timeouts', 'published_commands')


class ExecutorNode(LifecycleNode):
    """The plant-side policy executor (module docstring); entities made at configure."""

    def __init__(self, **node_options: Any) -> None:
        super().__init__(names.EXECUTOR_NODE, **node_options)
        self._values = parameters.declare(self, executor_parameters.EXECUTOR)
        parameters.declare_arrays(self)
        self.deferred = Deferred()
        self.finalized = threading.Event()
        self.configure_error = ''
        self.counters = dict.fromkeys(COUNTERS, 0)
        self._last_warn: dict[str, float] = {}
        self.task: tasks.Task | None = None
        self.source: PolicySource | None = None
        self.active = False
        self._entities: list[Any] = []
        self._watchdog: Any = None
        self._reset_run()
        service = self._service_change_state
        service.callback = partial(refuse_invalid_transitions, service.callback,
                                   self.get_logger())
        deliver_responses(self.services, self.get_logger())

    def _reset_run(self) -> None:
        self.latency_ms = LatencyHistogram()
        self.callback_ms = LatencyHistogram()
        self._order = StampOrder()
        self._last_state_ns = -1
        self._timed_out = False
        self._last_u: np.ndarray | None = None
        self._last_x: np.ndarray | None = None
        self._status = ('OK', 'unconfigured')
        self._sent_level: str | None = None

    @property
    def autostart(self) -> bool:
        """Whether to configure and activate at start-up."""
        return bool(self._values['autostart'])

    # ------------------------------------------------------------------ lifecycle

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Build the task, the policy executor, the subscriptions and the publishers."""
        try:
            self._configure()
        except Exception as error:  # noqa: BLE001 - a failed configure is reported, not raised
            self.configure_error = str(error) if isinstance(error, ValueError) \
                else f'{type(error).__name__}: {error}'
            self._release()
            if not self.autostart:
                self.get_logger().error(f'configure failed: {self.configure_error}')
            return FAILURE
        return SUCCESS

    def _configure(self) -> None:
        v = self._values
        task = robot_description.make_task(self, v['task'], v['task_args'],
                                           v['robot_description'],
                                           v['robot_description_timeout'])
        joints = parameters.joint_names(self.get_parameter(parameters.JOINT_NAMES).value)
        if joints is not None and len(joints) != len(task.joint_names):
            raise ValueError(f'joint_names {list(joints)} must name the '
                             f'{len(task.joint_names)} joints of {task.name} '
                             f'{list(task.joint_names)}, in order')
        reason = start_reason(task, str(v['start_output']))
        if reason:
            raise ValueError(reason)
        self.task, self.joints = task, joints
        self.command_names = command_joints(task, joints)
        self.source = PolicySource(task, float(v[names.POLICY_TIMEOUT]),
                                   float(v[names.POLICY_FUTURE_TOLERANCE]))
        self.start_output = StartOutput(task)
        self.start_output.prepare(str(v['start_output']))
        self._make_entities(task)
        self._reset_run()
        self._report('OK', 'configured: inactive')
        self.get_logger().info(f'configured (task {task.name}; '
                               f'{robot_description.joints_line(task)})')

    def _make_entities(self, task: tasks.Task) -> None:
        fmt = str(self._values['command_format'])
        topic = {t: self.resolve_topic_name(t) for t in (names.STATE_TOPIC, names.COMMAND_TOPIC)}
        state_qos = declare_overrides(self, SUBSCRIPTION, topic[names.STATE_TOPIC],
                                      STATE_SUBSCRIPTION_QOS)
        command_qos = declare_overrides(self, PUBLISHER, topic[names.COMMAND_TOPIC],
                                        COMMAND_QOS)
        self.pub_command = self.create_publisher(COMMAND_TYPES[fmt], names.COMMAND_TOPIC,
                                                 command_qos)
        self.pub_diag = self.create_publisher(DiagnosticArray, names.DIAGNOSTICS_TOPIC,
                                              DIAGNOSTICS_QOS)
        on_state: Any = self._on_state  # rclpy passes (message, info) to two arguments
        on_policy: Any = self._on_policy
        self._entities = [
            self.pub_command, self.pub_diag,
            self.create_subscription(JointState, names.STATE_TOPIC, on_state, state_qos),
            self.create_subscription(Float64MultiArray, names.POLICY_TOPIC, on_policy,
                                     POLICY_QOS, raw=True, qos_overriding_options=OVERRIDES),
            self.create_timer(float(self._values['diagnostics_period']),
                              self.publish_diagnostics,
                              clock=Clock(clock_type=ClockType.STEADY_TIME)),
        ]
        self._format = fmt
        n = len(task.joint_names)
        index = [task.joint_names.index(j) for j in task.actuated_joints
                 if j in task.joint_names]
        self._actuated = np.asarray(index) if len(index) == task.nu and task.nx == 2 * n \
            else None
        self._n = n

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Answer states from now on; no policy held until the planner sends one."""
        assert self.source is not None
        self.source.executor.clear()
        self.start_output.reset()
        self._order = StampOrder()
        self._last_state_ns, self._timed_out = -1, False
        self._watchdog = self.create_timer(WATCHDOG_S, self._check_timeout)
        self.active = True
        self._report('OK', 'active: no policy yet')
        self.get_logger().info('ready')
        return SUCCESS

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Stop answering; send the safe output (``inactive_output``) once."""
        self.active = False
        self._drop_watchdog()
        mode = str(self._values['inactive_output'])
        if self.task is not None:
            u = self._last_u if mode == 'hold' and self._last_u is not None \
                else np.zeros(self.task.nu)
            self._publish(u, self.get_clock().now().nanoseconds, self._last_x)
        self._status = ('OK', 'inactive')
        self.publish_diagnostics()
        self.get_logger().info(f'deactivated: sent {mode} output')
        return SUCCESS

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Destroy what configure made."""
        self._release()
        self._status = ('OK', 'unconfigured')
        self.get_logger().info('cleaned up')
        return SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """From any state: as deactivate (when active) and cleanup; then the process ends."""
        if self.active:
            self.on_deactivate(state)
        self._release()
        self.finalized.set()
        return SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        """A transition raised: release everything and go back to unconfigured."""
        self.get_logger().error('a lifecycle transition failed; cleaning up')
        self._release()
        return SUCCESS

    def _drop_watchdog(self) -> None:
        timer, self._watchdog = self._watchdog, None
        if timer is not None:
            timer.cancel()
            self.deferred.add(lambda: self.destroy_timer(timer))

    def _release(self) -> None:
        """Stop and drop the entities, between two spins (:class:`Deferred`)."""
        self.active = False
        self._drop_watchdog()
        entities, self._entities = self._entities, []
        for entity in entities:
            if hasattr(entity, 'cancel'):
                entity.cancel()

        def destroy() -> None:
            for entity in entities:
                self._destroy(entity)
        self.deferred.add(destroy)
        self.task = self.source = None

    def _destroy(self, entity: Any) -> None:
        for destroy in (self.destroy_publisher, self.destroy_subscription, self.destroy_timer):
            if destroy(entity):
                return

    # ------------------------------------------------------------------ messages

    def _on_policy(self, data: bytes, info: dict[str, Any]) -> None:
        source = self.source
        if source is None:
            return
        reason = source.receive(data, self.get_clock().now().nanoseconds)
        if reason is not None:
            self._warn('policy', f'refused a policy ({source.rejected} so far): {reason}')

    def _on_state(self, msg: JointState, info: dict[str, Any]) -> None:
        started_ns = time.time_ns()
        task, source = self.task, self.source
        if task is None or source is None:
            return
        try:
            x = state_from_msg(task, msg, self.joints)
        except MessageError as err:
            return self._reject(str(err))
        stamp = stamp_to_ns(msg.header.stamp)
        reason = self._stamp_reason(stamp)
        if reason:
            return self._reject(f'state {reason}')
        self._order.adopt(stamp)
        self._last_state_ns, self._timed_out = self.get_clock().now().nanoseconds, False
        self.counters['states'] += 1
        if not self.active:
            return
        u, status = source.command(x, stamp)
        if status == NO_POLICY:
            return self._start(x, stamp)
        key = 'commands' if status == OK else 'zero_commands'
        self._publish(u, stamp, x)
        self.counters[key] += 1
        done_ns = time.time_ns()
        self.latency_ms.add((done_ns - int(info['received_timestamp'])) * 1e-6)
        self.callback_ms.add((done_ns - started_ns) * 1e-6)
        if status == OK:
            if self._status != EXECUTING:
                self._report(*EXECUTING)
        elif self._status[0] == 'OK':
            self._report('WARN', f'policy {status.replace("_", "-")}: zero effort')

    def _stamp_reason(self, stamp: int) -> str | None:
        """Why a state's stamp is not trusted (the planner's rule, :mod:`i2c_ros.wire.stamps`)."""
        now = self.get_clock().now().nanoseconds
        timeout = float(self._values['state_timeout'])
        clock = self.get_clock()
        sim_time = isinstance(clock, ROSClock) and clock.ros_time_is_active
        future = timeout if sim_time else future_tolerance(timeout)
        return (untrusted(stamp, now, float(self._values['max_state_age']), future)
                or self._order.refuse(stamp, now, future))

    def _start(self, x: np.ndarray, stamp: int) -> None:
        """Before the first policy: the planner's ``start_output`` (or no command)."""
        assert self.task is not None
        mode = str(self._values['start_output'])
        try:
            u = self.start_output(mode, x)
        except (ValueError, np.linalg.LinAlgError) as err:
            return self._warn('start', f'start_output {mode} failed: {err}; no command')
        if u is None or not np.all(np.isfinite(u)):
            return
        self._publish(self.task.clip(u), stamp, x)
        self.counters['start_commands'] += 1

    def _reject(self, reason: str) -> None:
        self.counters['rejected_states'] += 1
        self._warn('reject', f'refused a state: {reason} '
                   f"({self.counters['rejected_states']} refused so far)")

    def _check_timeout(self) -> None:
        """After ``state_timeout`` without a state (once one came): zero effort."""
        if self.task is None or not self.active or self._last_state_ns < 0:
            return
        now = self.get_clock().now().nanoseconds
        idle = (now - self._last_state_ns) * 1e-9
        if idle <= float(self._values['state_timeout']):
            return
        if not self._timed_out:
            self._timed_out = True
            self.counters['timeouts'] += 1
            self._report('WARN', f'no state for {idle:.2f} s: zero effort')
        self._warn('timeout', f'no state for {idle:.2f} s; commanding zero effort')
        self._publish(np.zeros(self.task.nu), now, None)

    def _publish(self, u: np.ndarray, stamp: int, x: np.ndarray | None) -> None:
        """Publish ``u`` for the state ``x`` stamped ``stamp`` in the ``command_format``."""
        assert self.task is not None
        self._last_u, self._last_x = u.copy(), x
        self.counters['published_commands'] += 1
        if self._format == 'joint_state':
            msg: Any = command_to_msg(self.task, u, stamp, self.command_names)
        elif self._format == 'float64_array':
            msg = command_to_array(u)
        else:
            known = x is not None and self._actuated is not None
            pos = [x[self._actuated]] if known else None  # type: ignore[index]
            vel = [x[self._n + self._actuated]] if known else None  # type: ignore[index,operator]
            msg = command_to_trajectory(self.command_names, [u], stamp, self.task.dt, pos, vel)
        self.pub_command.publish(msg)

    # ------------------------------------------------------------------ status

    def _warn(self, key: str, text: str) -> None:
        now = time.monotonic()
        if now - self._last_warn.get(key, -1e9) >= THROTTLE_S:
            self._last_warn[key] = now
            self.get_logger().warning(text)

    def _report(self, level: str, message: str) -> None:
        """Set the status; sent at once on a new level, else by the timer."""
        self._status = (level, message)
        if level != self._sent_level:
            self.publish_diagnostics()

    def status_values(self) -> dict[str, object]:
        """The executor status's values: counters, the policy path's, the latency."""
        source, latency = self.source, self.latency_ms
        return {
            names.TASK: self.task.name if self.task is not None else '',
            'lifecycle_state': 'active' if self.active else 'inactive',
            'command_format': str(self._values['command_format']),
            **self.counters,
            **(source.counters() if source is not None else {}),
            names.COMMAND_LATENCY_MS_P50: latency.percentile(50),
            names.COMMAND_LATENCY_MS_P99: latency.percentile(99),
            names.COMMAND_LATENCY_MS_MAX: latency.max if latency.count else float('nan'),
            'command_callback_ms_p99': self.callback_ms.percentile(99),
        }

    def publish_diagnostics(self) -> None:
        """Send ``i2c_executor`` (module docstring) while configured."""
        if self.task is None:
            return
        level, message = self._status
        self._sent_level = level
        self.pub_diag.publish(diagnostics_to_msg(
            names.EXECUTOR_STATUS, self.get_fully_qualified_name(), level, message,
            self.status_values(), self.get_clock().now().nanoseconds))


def main(args: list[str] | None = None) -> int:
    """Run the executor until SIGINT, SIGTERM or the lifecycle shutdown; then exit 0."""
    return node_main.run(names.EXECUTOR_NODE, args, _session, fatal_prefix='cannot start: ')


@contextlib.contextmanager
def _session(stop: threading.Event) -> Iterator[Spin]:
    """The executor's process: its node on one single-threaded executor, spun by ``run``."""
    executor = SingleThreadedExecutor()
    node = None
    try:
        try:
            node = ExecutorNode()
        except ValueError as error:
            raise StartError(str(error)) from None
        priority = int(node.get_parameter(names.REALTIME_PRIORITY).value)
        refused = request_fifo(priority)
        if priority and refused:
            node.get_logger().warning(f'SCHED_FIFO priority {priority} refused: {refused}; '
                                      'normal scheduling (realtime_priority:=0 asks for none)')
        executor.add_node(node)
        if node.autostart:
            if node.trigger_configure() != SUCCESS:
                raise StartError(node.configure_error)
            node.trigger_activate()
        else:
            node.get_logger().info('unconfigured: waiting for ~/change_state')
        yield Spin(executor, done=node.finalized.is_set, between=node.deferred.run)
    finally:
        if node is not None:
            if not node.finalized.is_set():
                node.on_shutdown(LifecycleState('process exit', 0))
            node.deferred.run()
        executor.shutdown(timeout_sec=None)
        if node is not None:
            node.destroy_node()


if __name__ == '__main__':
    sys.exit(main())
