"""``planner_node``: timer-driven receding-horizon i2c with the expert controller.

Subscribes ``state`` (``sensor_msgs/JointState``); answers each state at once with
``command`` (``JointState`` effort, stamped with the state's stamp) and
``command_covariance``; replans on a timer in its own callback group (the compiled E-step
releases the GIL) and publishes ``plan`` and ``/diagnostics`` after each replan.
Parameters: :mod:`i2c_ros.ros.parameters` (generated from :mod:`i2c_ros.options`). Bad
states are refused with a throttled warning and a counter; no non-finite command is ever
published.
"""
from __future__ import annotations

import gc
import signal
import sys
import threading
import time
from collections import deque

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import SetParametersResult
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.logging import get_logger
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.timer import Timer
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from i2c_ros import tasks
from i2c_ros.layout import MessageError, stamp_to_ns, state_from_msg
from i2c_ros.receding_horizon import RecedingHorizon, ReplanResult, SolverError
from i2c_ros.ros import parameters
from i2c_ros.ros.conversions import (
    command_to_msg,
    covariance_to_msg,
    diagnostics_to_msg,
    plan_to_msg,
)
from i2c_ros.ros.qos import COMMAND_QOS, DIAGNOSTICS_QOS, PLAN_QOS, STATE_QOS

THROTTLE_S = 2.0
STATE_POLLS = 4


class PlannerNode(Node):
    """The i2c planner: commands on the state callback, replans on a timer.

    The state-to-command path lives on a second node, ``<name>_control``, spun by its own
    single-threaded executor in its own thread: its wait set holds one subscription, so a
    state is not held up behind the planning side's timers, services and replans (the
    compiled E-step releases the GIL). Parameters, ``plan`` and ``/diagnostics`` stay on
    ``planner_node``.
    """

    def __init__(self) -> None:
        super().__init__('planner_node')
        values = parameters.declare(self)
        self.task = tasks.make(values['task'], values['task_args'])
        self.planner = RecedingHorizon(self.task, parameters.planner_options(values))
        self._values = values
        self._pending: dict[str, object] = {}
        self._pending_lock = threading.Lock()
        self.add_on_set_parameters_callback(self._on_parameters)
        self.counters = {'states': 0, 'commands': 0, 'rejected_states': 0, 'replans': 0,
                         'overruns': 0, 'solver_failures': 0, 'timeouts': 0,
                         'non_finite_commands': 0}
        self._latency_ms: deque[float] = deque(maxlen=2000)
        self._callback_ms: deque[float] = deque(maxlen=2000)
        self._last_stamp = -1
        self._last_state_time = time.monotonic()
        self._newest: tuple[np.ndarray, int] | None = None
        self._planned_stamp = -1
        self._timed_out = False
        self._last_inside = True
        self._last_warn: dict[str, float] = {}
        self._last_result: ReplanResult | None = None
        self._status = ('OK', 'warming up')
        self._plan_points: dict = {}

        warm = self.planner.warm_up()
        self.get_logger().info(
            f'warm-up: {warm.iterations} iterations in {warm.solve_ms:.0f} ms '
            f'(task {self.task.name}, horizon {self.planner.task.horizon})')

        self._planning = MutuallyExclusiveCallbackGroup()
        self.control = Node(f'{self.get_name()}_control', namespace=self.get_namespace(),
                            start_parameter_services=False, enable_rosout=False)
        self.pub_command = self.control.create_publisher(JointState, 'command', COMMAND_QOS)
        self.pub_cov = self.control.create_publisher(Float64MultiArray, 'command_covariance',
                                                     COMMAND_QOS)
        self.control.create_subscription(JointState, 'state', self._on_state,  # type: ignore[arg-type]
                                         STATE_QOS,
                                         callback_group=MutuallyExclusiveCallbackGroup())
        self.pub_plan = self.create_publisher(JointTrajectory, 'plan', PLAN_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', DIAGNOSTICS_QOS)
        self._watchdog = self.create_timer(0.05, self._check_timeout,
                                           callback_group=self._planning)
        self._timer: Timer | None = None
        self._last_replan_start = 0.0
        self._make_timer()
        gc.collect()
        gc.freeze()
        self.get_logger().info('ready')

    def _make_timer(self) -> None:
        if self._timer is not None:
            self._timer.cancel()
            self.destroy_timer(self._timer)
            self._timer = None
        rate = float(self._values['replan_rate'])
        if self._values['replan_trigger'] == 'timer':
            self._timer = self.create_timer(1.0 / rate, self._replan,
                                            callback_group=self._planning)
        else:
            self._timer = self.create_timer(1.0 / (STATE_POLLS * rate), self._replan_on_state,
                                            callback_group=self._planning)

    def _replan_on_state(self) -> None:
        """State-triggered mode: replan on a new state, at most at ``replan_rate``."""
        period = 1.0 / float(self._values['replan_rate'])
        newest = self._newest
        fresh = newest is not None and newest[1] != self._planned_stamp
        if fresh and time.monotonic() - self._last_replan_start >= 0.9 * period:
            self._replan()

    def _warn(self, key: str, text: str) -> None:
        now = time.monotonic()
        if now - self._last_warn.get(key, -1e9) >= THROTTLE_S:
            self._last_warn[key] = now
            self.get_logger().warning(text)

    def _on_parameters(self, params: list) -> SetParametersResult:
        changes = {p.name: p.value for p in params}
        reason = parameters.validate(changes)
        if reason:
            return SetParametersResult(successful=False, reason=reason)
        with self._pending_lock:
            self._pending.update({k: v for k, v in changes.items() if k in parameters.BY_NAME})
        return SetParametersResult(successful=True, reason='applies at the next replan')

    def _on_state(self, msg: JointState, info: dict) -> None:
        started_ns = time.time_ns()
        received_ns = int(info['received_timestamp'])
        try:
            x = state_from_msg(self.task, msg)
        except MessageError as err:
            return self._reject(str(err))
        stamp = stamp_to_ns(msg.header.stamp)
        if stamp <= self._last_stamp:
            return self._reject('state stamped before the previous one')
        age = (received_ns - stamp) * 1e-9
        if age > float(self._values['max_state_age']):
            return self._reject(f'state is {age:.3f} s old')
        self._last_stamp = stamp
        self._last_state_time = time.monotonic()
        self._timed_out = False
        self.counters['states'] += 1
        self.planner.adopt_origin(stamp)
        plan = self.planner.plan
        if plan is None:
            return
        action = plan.act(x, stamp)
        u, cov = action.u, action.cov
        if not (np.all(np.isfinite(u)) and np.all(np.isfinite(cov))):
            self.counters['non_finite_commands'] += 1
            self._warn('nonfinite', 'policy gave a non-finite command; sending zero effort')
            u, cov = np.zeros(self.task.nu), np.zeros((self.task.nu, self.task.nu))
        self.pub_command.publish(command_to_msg(self.task, u, stamp))
        self.pub_cov.publish(covariance_to_msg(cov))
        done_ns = time.time_ns()
        self._latency_ms.append((done_ns - received_ns) * 1e-6)
        self._callback_ms.append((done_ns - started_ns) * 1e-6)
        self.counters['commands'] += 1
        self._last_inside = action.inside
        self._newest = (x, stamp)

    def _reject(self, reason: str) -> None:
        self.counters['rejected_states'] += 1
        self._warn('reject', f'refused a state: {reason} '
                   f"({self.counters['rejected_states']} refused so far)")

    def _check_timeout(self) -> None:
        idle = time.monotonic() - self._last_state_time
        if idle <= float(self._values['state_timeout']) or self._last_stamp < 0:
            return
        if not self._timed_out:
            self._timed_out = True
            self.counters['timeouts'] += 1
            self.planner.reset()
            self._newest = None
            self._status = ('WARN', f'no state for {idle:.2f} s: zero effort')
            self.publish_diagnostics()
        self._warn('timeout', f'no state for {idle:.2f} s; commanding zero effort')
        zero = np.zeros(self.task.nu)
        now = self.get_clock().now().nanoseconds
        self.pub_command.publish(command_to_msg(self.task, zero, now))
        self.pub_cov.publish(covariance_to_msg(np.zeros((self.task.nu, self.task.nu))))

    def _apply_pending(self) -> None:
        with self._pending_lock:
            changes, self._pending = self._pending, {}
        if not changes:
            return
        self._values.update(changes)
        self.planner.configure(parameters.planner_options(self._values))
        if 'replan_rate' in changes or 'replan_trigger' in changes:
            self._make_timer()
        self.get_logger().info(f'applied parameters {sorted(changes)}')

    def _replan(self) -> None:
        self._last_replan_start = time.monotonic()
        self._apply_pending()
        newest = self._newest
        if newest is None or newest[1] == self._planned_stamp:
            return
        self._planned_stamp = newest[1]
        x, stamp = newest
        try:
            result = self.planner.replan(x, stamp)
        except SolverError as err:
            self.counters['solver_failures'] += 1
            self._status = ('ERROR', f'solver failed ({err}); kept the last good policy')
            self.get_logger().error(self._status[1])
            self.publish_diagnostics()
            return
        self.counters['replans'] += 1
        period_ms = 1e3 / float(self._values['replan_rate'])
        if result.solve_ms > period_ms:
            self.counters['overruns'] += 1
        self._last_result = result
        self._status = ('OK', 'cold start' if result.cold else 'replanned')
        sol = result.plan.solution
        self.pub_plan.publish(plan_to_msg(self.planner.task, sol.state_mean, sol.input_mean,
                                          stamp, max_points=int(self._values['plan_points']),
                                          reuse=self._plan_points))
        self.publish_diagnostics()

    def publish_diagnostics(self) -> None:
        """One ``DiagnosticStatus`` named ``i2c_planner`` with the planner's figures."""
        r = self._last_result
        lat50, lat99 = _percentiles(self._latency_ms, (50, 99))
        (callback99,) = _percentiles(self._callback_ms, (99,))
        newest = self._newest
        now = self.get_clock().now().nanoseconds
        values = {
            'task': self.task.name,
            'solve_ms': r.solve_ms if r else float('nan'),
            'iterations': r.iterations if r else 0,
            'alpha': r.plan.solution.alpha if r else float('nan'),
            'expected_cost': r.plan.solution.expected_cost if r else float('nan'),
            'gate_inside': bool(self._last_inside),
            'cold_start': bool(r.cold) if r else True,
            'shift': r.shift if r else 0,
            'state_age_ms': (now - newest[1]) * 1e-6 if newest else float('nan'),
            'command_latency_ms_p50': lat50,
            'command_latency_ms_p99': lat99,
            'command_callback_ms_p99': callback99,
            **self.counters,
        }
        level, message = self._status
        self.pub_diag.publish(diagnostics_to_msg('i2c_planner', self.get_name(), level,
                                                 message, values, now))


def _percentiles(samples: deque, q: tuple[float, ...]) -> list[float]:
    """Percentiles ``q`` of ``samples`` in one pass (NaN when there are none).

    ``list`` copies the deque in one step under the GIL, while the control thread appends.
    """
    values = list(samples)
    if not values:
        return [float('nan')] * len(q)
    return [float(v) for v in np.percentile(values, q)]


def main(args: list[str] | None = None) -> int:
    """Run the planner until SIGINT or SIGTERM, then finish in-flight callbacks and exit 0."""
    sys.setswitchinterval(1e-4)
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    planning = MultiThreadedExecutor(num_threads=2)
    control = SingleThreadedExecutor()
    node = None
    control_thread = None
    try:
        try:
            node = PlannerNode()
        except ValueError as error:
            get_logger('planner_node').fatal(f'cannot start: {error}')
            return 1
        planning.add_node(node)
        control.add_node(node.control)
        control_thread = threading.Thread(target=_spin, args=(control, stop), daemon=True,
                                          name='control')
        control_thread.start()
        while not stop.is_set() and rclpy.ok():
            planning.spin_once(timeout_sec=0.1)
    except ExternalShutdownException:
        pass
    finally:
        stop.set()
        if control_thread is not None:
            control_thread.join(timeout=5.0)
        control.shutdown(timeout_sec=None)
        planning.shutdown(timeout_sec=None)
        if node is not None:
            node.control.destroy_node()
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


def _spin(executor: SingleThreadedExecutor, stop: threading.Event) -> None:
    """Spin the control executor until ``stop`` is set."""
    try:
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except ExternalShutdownException:
        pass


if __name__ == '__main__':
    sys.exit(main())
