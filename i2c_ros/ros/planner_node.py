"""``planner_node``: a managed (lifecycle) node running receding-horizon i2c.

Lifecycle (``~/change_state``, ``~/get_state``, ... as nav2's lifecycle manager drives
them): *configure* loads the task, builds the planner, compiles and solves cold (a warm-up
from the task's ``q0`` that only prepares the solver: its plan answers no state), and
creates the control side (:mod:`i2c_ros.ros.control`: ``state`` in, ``command`` and
``command_covariance`` out, on its own node and executor thread), the goal topics
(:mod:`i2c_ros.ros.goal_input`: ``goal_pose``, ``goal_joints``) and the publishers;
*activate* starts the replan timer and the watchdog; *deactivate* stops both and sends
the safe output once (``inactive_output``); *cleanup* destroys what configure made;
*shutdown* (from any state) does the same and ends the process. ``autostart`` (default
true) configures and activates at start-up, as a plain node would.

Safe start: the first plan of a start (activation, the first state after a state timeout)
is solved from the newest received state (cold, or warm-started from the warm-up plan
inside its gate: :func:`~i2c_ros.ros.task_settings.start_plan`); until it exists states
get the ``start_output`` (:mod:`i2c_ros.ros.task_settings`). Goals and cost weight
changes (``position_weight``, ...) apply at the next replan, warm-started.
After each replan the planning side publishes ``policy``, ``plan`` (``JointTrajectory`` of
the posterior means) and ``plan_markers`` (``MarkerArray``, only while someone subscribes
and the task has visual points). Its status ``i2c_planner`` goes to ``/diagnostics`` every
``diagnostics_period`` seconds of wall time while configured, and at once when its level
changes, for the first plan of an activation and at deactivate.
Timers, state ages, timeouts and stamps are in ROS time (sim time under ``use_sim_time``).
Parameters: :mod:`i2c_ros.ros.parameters`; QoS overrides: :mod:`i2c_ros.ros.qos`. Bad
states and goals are refused with a throttled warning and a counter; no non-finite command
is ever published. A failed warm-up fails configure with its reason (with ``autostart``
one FATAL line, exit code 1); a failed replan keeps the last policy, counts
``solver_failures``, reports ERROR and logs one ERROR line per ``THROTTLE_S``.
"""
from __future__ import annotations

import contextlib
import gc
import sys
import threading
import time
from collections.abc import Iterator
from functools import partial
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import SetParametersResult
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.executors import (
    Executor,
    MultiThreadedExecutor,
    SingleThreadedExecutor,
)
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.publisher import Publisher
from rclpy.timer import Timer
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from i2c_ros import tasks
from i2c_ros.planner.receding_horizon import Plan, RecedingHorizon, ReplanResult, SolverError
from i2c_ros.ros import node_main, parameters, robot_description, task_settings
from i2c_ros.ros.control import ControlSide, spin_control
from i2c_ros.ros.conversions import diagnostics_to_msg, plan_to_msg, policy_to_msg
from i2c_ros.ros.goal_input import GOAL_COUNTERS, GoalInput
from i2c_ros.ros.latency import LatencyHistogram
from i2c_ros.ros.lifecycle_support import (
    Deferred,
    deliver_responses,
    refuse_invalid_transitions,
)
from i2c_ros.ros.markers import PointFunction, plan_markers, visual_points
from i2c_ros.ros.node_main import Spin, StartError
from i2c_ros.ros.planner_status import replan_values
from i2c_ros.ros.qos import DIAGNOSTICS_QOS, MARKERS_QOS, OVERRIDES, PLAN_QOS, POLICY_QOS
from i2c_ros.wire import names
from i2c_ros.wire.policy_message import encode

THROTTLE_S = 2.0
STATE_POLLS = 4
SUCCESS, FAILURE = TransitionCallbackReturn.SUCCESS, TransitionCallbackReturn.FAILURE
COUNTERS = ('states', 'commands', 'start_commands', 'rejected_states', 'replans', 'overruns',
            'solver_failures', 'timeouts', 'non_finite_commands', 'published_commands',
            *GOAL_COUNTERS)


class PlannerNode(LifecycleNode):
    """The i2c planner: commands on the state callback, replans on a timer (module docstring).

    ``control_executor`` spins the control side's node (added at configure, removed at
    cleanup). Parameters are declared at construction; everything else is made at
    configure.
    """

    def __init__(self, control_executor: Executor, **node_options: Any) -> None:
        super().__init__(names.PLANNER_NODE, **node_options)
        self._values = parameters.declare(self)
        parameters.declare_arrays(self)
        parameters.accept_integers_for_doubles(self)
        self._control_executor = control_executor
        self.deferred_planning = Deferred()
        self.deferred_control = Deferred()
        self._pending: dict[str, object] = {}
        self._pending_lock = threading.Lock()
        self.add_on_set_parameters_callback(self._on_parameters)
        self.counters = dict.fromkeys(COUNTERS, 0)
        self._last_warn: dict[str, float] = {}
        self._planning = MutuallyExclusiveCallbackGroup()
        self.task: tasks.Task | None = None
        self.planner: RecedingHorizon | None = None
        self.control: ControlSide | None = None
        self.goals: GoalInput | None = None
        self._points: PointFunction | None = None
        self._run_publishers: list[Publisher] = []
        self._run_timers: list[Timer] = []
        self._timer: Timer | None = None
        self._diag_timer: Timer | None = None
        self.configure_error = ''
        self.finalized = threading.Event()
        self._reset_run()
        service = self._service_change_state
        service.callback = partial(refuse_invalid_transitions, service.callback,
                                   self.get_logger())
        deliver_responses(self.services, self.get_logger())  # lifecycle and parameters

    def _reset_run(self) -> None:
        self._planned_stamp = -1
        self._last_result: ReplanResult | None = None
        self._status = ('OK', 'unconfigured')
        self._sent_level: str | None = None
        self._solve_ms = LatencyHistogram()
        self._plan_points: dict = {}
        self._last_replan_ns = -(2 ** 62)

    @property
    def autostart(self) -> bool:
        """Whether to configure and activate at start-up."""
        return bool(self._values['autostart'])

    # ------------------------------------------------------------------ lifecycle

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Load the task, compile and solve cold; create the control side and publishers."""
        try:
            self._configure()
        except Exception as error:  # noqa: BLE001 - a failed configure is reported, not raised
            self.configure_error = str(error) if isinstance(error, (ValueError, SolverError)) \
                else f'{type(error).__name__}: {error}'
            self._release()
            if not self.autostart:
                self.get_logger().error(f'configure failed: {self.configure_error}')
            return FAILURE
        return SUCCESS

    def _configure(self) -> None:
        for spec in parameters.PLANNER:
            self._values[spec.name] = self.get_parameter(spec.name).value
        joints = parameters.joint_names(self.get_parameter(parameters.JOINT_NAMES).value)
        v = self._values
        task = robot_description.make_task(self, v['task'], v['task_args'],
                                           v['robot_description'],
                                           v['robot_description_timeout'])
        if joints is not None and len(joints) != len(task.joint_names):
            raise ValueError(f'joint_names {list(joints)} must name the '
                             f'{len(task.joint_names)} joints of {task.name} '
                             f'{list(task.joint_names)}, in order')
        planner = RecedingHorizon(task, parameters.planner_options(self._values))
        task_settings.check_task(task, v)
        reason = task_settings.set_weights(planner, task, task_settings.given_weights(v))
        if reason:
            raise ValueError(reason)
        try:
            warm = planner.warm_up()
        except SolverError as error:
            raise SolverError(f'the warm-up solve of {task.name} failed: {error}') from None
        self.task, self.planner = task, planner
        self.get_logger().info(
            f'warm-up: {warm.iterations} iterations in {warm.solve_ms:.0f} ms '
            f'(task {task.name}, horizon {planner.task.horizon}; '
            f'{robot_description.joints_line(task)})')
        self.pub_plan = self.create_publisher(JointTrajectory, names.PLAN_TOPIC, PLAN_QOS,
                                              qos_overriding_options=OVERRIDES)
        self.pub_markers = self.create_publisher(MarkerArray, names.MARKERS_TOPIC, MARKERS_QOS,
                                                 qos_overriding_options=OVERRIDES)
        self.pub_diag = self.create_publisher(DiagnosticArray, names.DIAGNOSTICS_TOPIC,
                                              DIAGNOSTICS_QOS)
        self.pub_policy = self.create_publisher(Float64MultiArray, names.POLICY_TOPIC,
                                                POLICY_QOS, qos_overriding_options=OVERRIDES)
        self._run_publishers = [self.pub_plan, self.pub_markers, self.pub_diag, self.pub_policy]
        self.control = ControlSide(self, task, planner, self._values,
                                   None if joints is None else list(joints), self.counters,
                                   self._warn)
        self._control_executor.add_node(self.control.node)
        self.goals = GoalInput(self, planner, self._newest_state, self.counters, self._warn,
                               self._planning)
        self._points = visual_points(planner.task)
        self._reset_run()
        self._diag_timer = self.create_timer(
            float(self._values['diagnostics_period']), self.publish_diagnostics,
            callback_group=self._planning, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._report('OK', 'configured: inactive')
        gc.collect()
        gc.freeze()
        self.get_logger().info('configured')

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Start the replan timer and the watchdog; states get commands from now on."""
        control, planner = self.control, self.planner
        assert control is not None and planner is not None
        if self._last_result is not None:  # a reactivation: no command from the old plan
            planner.reset()
            control.stale_plan = planner.plan
        self._apply_pending(planner)
        control.newest = None
        control.last_state_ns = self.get_clock().now().nanoseconds
        control.active = True
        self._run_timers = [self.create_timer(0.05, self._check_timeout,
                                          callback_group=self._planning)]
        self._make_timer()
        self._status, self._sent_level = ('OK', 'active: warming up'), None  # first plan: at once
        self.get_logger().info('ready')
        return SUCCESS

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Stop replanning and commanding; send the safe output once."""
        if self.control is not None:
            self.control.active = False
            self.control.publish_safe(str(self.get_parameter('inactive_output').value))
        self._destroy_timers()
        self._status = ('OK', 'inactive')
        self.publish_diagnostics()  # at once: the last status before the node goes quiet
        self.get_logger().info(
            f"deactivated: sent {self.get_parameter('inactive_output').value} output")
        return SUCCESS

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Destroy the control side, the publishers and the planner."""
        self._release()
        self._status = ('OK', 'unconfigured')
        self.get_logger().info('cleaned up')
        return SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """From any state: as deactivate (when active) and cleanup; then the process ends."""
        if self.control is not None and self.control.active:
            self.on_deactivate(state)
        self._release()
        self.finalized.set()
        return SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        """A transition raised: release everything and go back to unconfigured."""
        self.get_logger().error('a lifecycle transition failed; cleaning up')
        self._release()
        return SUCCESS

    def _destroy_timers(self) -> None:
        timers = [t for t in (*self._run_timers, self._timer) if t is not None]
        self._run_timers, self._timer = [], None
        for timer in timers:
            timer.cancel()
        self.deferred_planning.add(lambda: [self.destroy_timer(t) for t in timers])

    def _release(self) -> None:
        """Stop and drop what configure made.

        The entities are destroyed by the thread that spins their executor, between two
        spins (:class:`Deferred`).
        """
        self._destroy_timers()
        diag_timer, self._diag_timer = self._diag_timer, None
        if diag_timer is not None:
            diag_timer.cancel()
            self.deferred_planning.add(lambda: self.destroy_timer(diag_timer))
        control, publishers, goals = self.control, self._run_publishers, self.goals
        self.control, self._run_publishers, self.goals = None, [], None
        if goals is not None:
            self.deferred_planning.add(goals.destroy)
        self.task = self.planner = None
        if control is not None:
            control.active = False
            executor = self._control_executor

            def drop_control() -> None:
                executor.remove_node(control.node)
                control.destroy()
            self.deferred_control.add(drop_control)
        self.deferred_planning.add(lambda: [self.destroy_publisher(p) for p in publishers])
        gc.unfreeze()

    # ------------------------------------------------------------------ timers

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
        period_ns = 1e9 / float(self._values['replan_rate'])
        control = self.control
        newest = None if control is None else control.newest
        fresh = newest is not None and newest[1] != self._planned_stamp
        now = self.get_clock().now().nanoseconds
        if fresh and now - self._last_replan_ns >= 0.9 * period_ns:
            self._replan()

    def _warn(self, key: str, text: str) -> None:
        now = time.monotonic()
        if now - self._last_warn.get(key, -1e9) >= THROTTLE_S:
            self._last_warn[key] = now
            self.get_logger().warning(text)

    def _newest_state(self) -> np.ndarray | None:
        newest = None if self.control is None else self.control.newest
        return None if newest is None else newest[0]

    def _on_parameters(self, params: list) -> SetParametersResult:
        changes = {p.name: p.value for p in params}
        reason = parameters.validate(changes) \
            or task_settings.change_reason(self.task, self.planner, changes)
        if reason:
            return SetParametersResult(successful=False, reason=reason)
        with self._pending_lock:
            self._pending.update({k: v for k, v in changes.items() if k in parameters.BY_NAME})
        return SetParametersResult(successful=True, reason='applies at the next replan')

    def _check_timeout(self) -> None:
        control = self.control
        idle = None if control is None else control.check_timeout()
        if idle is None:
            return
        if idle[1]:
            self.counters['timeouts'] += 1
            self._report('WARN', f'no state for {idle[0]:.2f} s: zero effort')
        self._warn('timeout', f'no state for {idle[0]:.2f} s; commanding zero effort')

    def _apply_pending(self, planner: RecedingHorizon) -> None:
        with self._pending_lock:
            changes, self._pending = self._pending, {}
        if not changes:
            return
        self._values.update(changes)
        if any(name in parameters.OPTIONS for name in changes):
            planner.configure(parameters.planner_options(self._values))
        if 'replan_rate' in changes or 'replan_trigger' in changes:
            self._make_timer()
        self.get_logger().info(f'applied parameters {sorted(changes)}')

    def _replan(self) -> None:
        control, planner = self.control, self.planner
        if control is None or planner is None or not control.active:
            return
        self._last_replan_ns = self.get_clock().now().nanoseconds
        self._apply_pending(planner)
        newest = control.newest
        if newest is None or newest[1] == self._planned_stamp:
            return
        self._planned_stamp = newest[1]
        x, stamp = newest
        first = control.stale_plan is not None or not planner.started
        try:
            result = task_settings.start_plan(planner, x, stamp) if first \
                else planner.replan(x, stamp)
        except Exception as error:  # noqa: BLE001 - a failed replan keeps the last policy
            self._solver_failed(planner, error)
            return
        control.stale_plan = None
        if self.goals is not None:
            self.goals.replanned()
        self.counters['replans'] += 1
        period_ms = 1e3 / float(self._values['replan_rate'])
        if not (first and result.solve_ms > period_ms):  # else stale: the overdue replan's
            self._publish_policy(result.plan)  # first, for a plant-side executor
        if result.solve_ms > period_ms:
            self.counters['overruns'] += 1
        self._last_result = result
        self._solve_ms.add(result.solve_ms)
        sol = result.plan.solution
        self.pub_plan.publish(plan_to_msg(planner.task, sol.state_mean, sol.input_mean,
                                          stamp, max_points=int(self._values['plan_points']),
                                          reuse=self._plan_points))
        if self._points is not None and self.pub_markers.get_subscription_count() > 0:
            self.pub_markers.publish(plan_markers(self._points, sol.state_mean, sol.state_cov,
                                                  stamp, str(self._values['frame_id']),
                                                  task=planner.base_task))
        self._report('OK', 'cold start' if result.cold else 'replanned')

    def _solver_failed(self, planner: RecedingHorizon, error: Exception) -> None:
        """Count a failed replan, log it (throttled), report ERROR; any error: no traceback."""
        planner.reset()
        self.counters['solver_failures'] += 1
        reason = str(error) if isinstance(error, SolverError) \
            else f'{type(error).__name__}: {error}'
        text = f'solver failed: {reason}; kept the last good policy'
        self.get_logger().error(f"{text} ({self.counters['solver_failures']} failures so far)",
                                throttle_duration_sec=THROTTLE_S)
        self._report('ERROR', text)

    def _publish_policy(self, plan: Plan) -> None:
        """``policy``: the plan's policy message (docs/policy.md), ``policy_steps`` long."""
        try:
            v = self._values
            message = plan.message(v['policy_steps'], v['policy_dtype'], 1 / v['replan_rate'])
            self.pub_policy.publish(policy_to_msg(encode(message)))
        except ValueError as err:
            self._warn('policy', f'policy not sent: {err}')

    def _report(self, level: str, message: str) -> None:
        """Set the status; sent at once on a new level, else by the timer."""
        self._status = (level, message)
        if level != self._sent_level:
            self.publish_diagnostics()

    def publish_diagnostics(self) -> None:
        """Send ``i2c_planner``: the last replan's figures, the run's percentiles, counters."""
        control, r, task, solve = self.control, self._last_result, self.task, self._solve_ms
        goals = self.goals
        if control is None or task is None or goals is None:
            return
        now = self.get_clock().now().nanoseconds
        values = {
            **replan_values(task.name, r, solve),
            **control.status_values(now),
            **goals.status_values(*(float(self.get_parameter(name).value) for name in
                                    ('goal_tolerance_m', 'goal_tolerance_rad'))),
            **self.counters,
        }
        level, message = self._status
        self._sent_level = level
        self.pub_diag.publish(diagnostics_to_msg(names.PLANNER_STATUS,
                                                 self.get_fully_qualified_name(), level,
                                                 message, values, now))


def main(args: list[str] | None = None) -> int:
    """Run the planner until SIGINT, SIGTERM or the lifecycle shutdown; then exit 0.

    With ``autostart`` a failed configure (a bad task, say) ends the process with one
    FATAL line and exit code 1 (:mod:`i2c_ros.ros.node_main`).
    """
    return node_main.run(names.PLANNER_NODE, args, _session, fatal_prefix='cannot start: ')


@contextlib.contextmanager
def _session(stop: threading.Event) -> Iterator[Spin]:
    """The planner's process: its node, with two executors and the control thread.

    The planning side is on a two-thread executor that :func:`~i2c_ros.ros.node_main.run`
    spins, the control side's node on one of its own, spun by the control thread
    (:func:`~i2c_ros.ros.control.spin_control`); at exit the lifecycle shutdown, then both
    executors.
    """
    sys.setswitchinterval(1e-4)
    planning = MultiThreadedExecutor(num_threads=2)
    control = SingleThreadedExecutor()
    node = None
    control_thread: threading.Thread | None = None
    try:
        try:
            node = PlannerNode(control)
        except ValueError as error:
            raise StartError(str(error)) from None
        priority = int(node.get_parameter(names.REALTIME_PRIORITY).value)
        control_thread = threading.Thread(target=spin_control, daemon=True, name='control',
                                          args=(control, stop, node.deferred_control,
                                                priority, node.get_logger()))
        planning.add_node(node)
        control_thread.start()
        if node.autostart:
            if node.trigger_configure() != SUCCESS:
                raise StartError(node.configure_error)
            node.trigger_activate()
        else:
            node.get_logger().info('unconfigured: waiting for ~/change_state')
        yield Spin(planning, done=node.finalized.is_set, between=node.deferred_planning.run)
    finally:
        stop.set()
        if control_thread is not None and control_thread.is_alive():
            control_thread.join(timeout=5.0)
        if node is not None:
            if not node.finalized.is_set():
                node.on_shutdown(LifecycleState('process exit', 0))
            node.deferred_control.run()
            node.deferred_planning.run()
        control.shutdown(timeout_sec=None)
        planning.shutdown(timeout_sec=None)
        if node is not None:
            node.destroy_node()


if __name__ == '__main__':
    sys.exit(main())
