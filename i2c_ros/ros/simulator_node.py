"""The plant simulator node ``simulator_node`` and its recorder (method section 7).

Each step, on a steady wall timer of period ``dt / time_scale`` (``dt`` the task's), the
node advances the plant of the task with the held input and the plant noise::

    x <- f(x, u_held) + eta,   eta ~ N(0, process_noise * I)

(``f`` clips ``u``, method section 7; with ``engine: mujoco``, ``f`` is MuJoCo's and the
noise a generalised force, :mod:`i2c_ros.engines.plant`) and publishes ``state``
(``sensor_msgs/JointState`` stamped with the node clock, :mod:`i2c_ros.wire.decode`); with
``publish_clock``, ``/clock`` first, in the plant's time
(:mod:`i2c_ros.ros.simulator_parameters`). A late timer tick makes up the steps it missed
(at most ``MAX_CATCH_UP``, counted in ``catch_up_steps``), so a loaded machine slows the
state rate, not the plant (the first step waits for an on-time tick, so the first two
states are a period apart); on its own ``/clock`` a late tick is one step, and the plant
time (everyone's ROS time) runs slower instead. With ``control_source: policy`` each
step's input comes from the latest ``policy`` message instead
(:mod:`i2c_ros.ros.policy_source`), recorded as ``applied_input``.

A task that plans a subset of the robot's joints (``planned_joints`` / ``locked_joints``
of the URDF tasks) is simulated as a position-controlled robot holds the others: the plant
is the reduced model (the locked joints rigid at their positions), and every ``state``
carries the locked joints after the planned ones, at their locked positions with zero
velocity (:func:`~i2c_ros.ros.conversions.state_to_msg`), so that ``robot_state_publisher``
sees the whole robot; a command naming a locked joint is refused
(:func:`~i2c_ros.wire.decode.command_from_msg` says why).

``command`` is held until the next one and drops to zero after ``command_timeout``
(:mod:`i2c_ros.ros.command_source`, with what it refuses and counts).

A URDF task's robot is drawn on ``robot_markers`` (``visualization_msgs/MarkerArray``, the
links and joints by forward kinematics in the URDF's root frame, ``robot_markers_rate``
per second of plant time), sent only while someone subscribes and recorded
(:class:`~i2c_ros.ros.simulator_record.RobotMarkers`).

Recording (``bag_path``, ``''`` disables it): the MCAP bag (:mod:`i2c_ros.bag.writer`,
through :mod:`i2c_ros.ros.node_recorder`) holds ``state`` and ``robot_markers`` as
published, and ``command``, ``command_covariance``, ``plan``, ``policy``, the planner's
goals (``goal_pose``, ``goal_joints``: whoever sends them, the planner's topics, so that
``i2c-ros analyze`` reports each goal) and ``/diagnostics`` as received (raw bytes),
with the metadata records ``i2c_ros.simulator_parameters`` (at start and after each change,
:mod:`i2c_ros.ros.simulator_record`), ``i2c_ros.planner_parameters`` (once matched) and
``i2c_ros.simulator_summary`` (counters, at close). The status ``simulator`` goes to
``/diagnostics`` every ``diagnostics_period`` seconds of wall time (ROS convention: about
1 Hz), and at once after a step that changes its level (a command or policy timed out,
or back), and so into the bag (plans and policies: one in ``record_plans_every``).

Topics are relative (``/diagnostics``, ``/clock`` aside); the QoS of ``state``, ``/clock``,
``command`` and ``policy`` can be overridden with the parameters
``qos_overrides.<topic>.<publisher|subscription>.<policy>``
(:data:`i2c_ros.ros.qos.OVERRIDABLE`); that of ``/diagnostics`` and of the recording-only
subscriptions is fixed. SIGINT and SIGTERM stop the node cleanly (bag finalised, exit code
0).
"""
from __future__ import annotations

import contextlib
import sys
import threading
import time
from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterException
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from i2c_ros import tasks
from i2c_ros.engines.plant import engine_line, make_plant
from i2c_ros.ros import node_main, robot_description, simulator_parameters
from i2c_ros.ros.command_source import CommandSource
from i2c_ros.ros.conversions import COMMAND_TYPES, diagnostics_to_msg, ns_to_stamp, state_to_msg
from i2c_ros.ros.lifecycle_support import deliver_responses
from i2c_ros.ros.node_main import Spin, StartError
from i2c_ros.ros.node_recorder import NodeRecorder
from i2c_ros.ros.parameters import accept_integers_for_doubles, validate
from i2c_ros.ros.policy_source import PolicySource
from i2c_ros.ros.qos import CLOCK_QOS, DIAGNOSTICS_QOS, OVERRIDES, PLANT_COMMAND_QOS, STATE_QOS
from i2c_ros.ros.serialization import serialize
from i2c_ros.ros.simulator_record import RobotMarkers, has_robot, parameter_record
from i2c_ros.wire import names

NODE_NAME = names.SIMULATOR_NODE
DRAIN_SECONDS = 0.25
MAX_CATCH_UP = 5
"""Plant steps one late timer tick may make up (zero-order hold on the held input)."""
PARAMETER_FETCH_S = 5.0
"""How long the simulator looks for the planner's parameter services once matched."""
RECORDING_MATCH_S = 2.0
"""How long the first step waits for the recorder's subscriptions to match (recording)."""
RECORDED_TOPICS: dict[str, type] = {
    names.COVARIANCE_TOPIC: Float64MultiArray,
    names.PLAN_TOPIC: JointTrajectory,
    names.DIAGNOSTICS_TOPIC: DiagnosticArray,
    names.GOAL_POSE_TOPIC: PoseStamped,
    names.GOAL_JOINTS_TOPIC: JointState,
}
"""Topics recorded as received (reliable, by the recorder's own readers), besides ``state``
and ``robot_markers`` (as published) and ``command`` (also a reader of its own: the plant's
best-effort, keep-last-1 reader applies the newest command and drops one overtaken)."""


class SimulatorNode(Node):
    """Simulate a task's plant, hold commands, publish ``state`` and record the bag.

    ``node_options`` go to :class:`rclpy.node.Node` (for example ``context``,
    ``parameter_overrides``). Raises ``ValueError`` for invalid parameters.
    """

    _bag_path: str
    """The file being recorded to (the parameter, numbered if it existed), ``''``: none."""

    def __init__(self, **node_options: Any) -> None:
        super().__init__(NODE_NAME, **node_options)
        self._closed = False
        self._lock = threading.Lock()
        self._declare_parameters()
        accept_integers_for_doubles(self)
        deliver_responses(self.services, self.get_logger())  # its parameter services

        self._state_pub = self.create_publisher(JointState, names.STATE_TOPIC, STATE_QOS,
                                                qos_overriding_options=OVERRIDES)
        self._clock_pub = (self.create_publisher(ClockMsg, names.CLOCK_TOPIC, CLOCK_QOS,
                                                 qos_overriding_options=OVERRIDES)
                           if self._publish_clock else None)
        self._diag_pub = self.create_publisher(DiagnosticArray, names.DIAGNOSTICS_TOPIC,
                                               DIAGNOSTICS_QOS)
        self._state_topic = self._state_pub.topic_name

        self._recorder: NodeRecorder | None = None
        if self._bag_path:
            self._recorder = NodeRecorder(self, self._bag_path, now=self.now_ns)
            self._bag_path = str(self._recorder.path)
            self._recorder.decimate((names.PLAN_TOPIC, names.POLICY_TOPIC), self._plans_every)
            self._recorder.add_topic(self._state_topic, JointState, [STATE_QOS])
            self._record_parameters()

        self._command_topic = self.resolve_topic_name(names.COMMAND_TOPIC)
        on_command: Any = self._on_command  # rclpy calls it with (message, info)
        self._command_type = self._commands.command_type
        self.create_subscription(self._command_type, names.COMMAND_TOPIC, on_command,
                                 PLANT_COMMAND_QOS, raw=True, qos_overriding_options=OVERRIDES)
        self._policy.attach(self, self._recorder, self.now_ns)
        if self._recorder is not None:  # every command, also one the plant's reader drops
            self._recorder.subscribe({**RECORDED_TOPICS, names.COMMAND_TOPIC: self._command_type})
        self._robot_markers = RobotMarkers(self, self._task, self._markers_rate,
                                           self._recorder) if has_robot(self._task) else None

        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._first_tick_ns: int | None = None
        self._matched_at: float | None = None
        self._start_deferred = False
        self._fetch_until: float | None = None
        self._states_published = 0
        self._catch_up_steps = 0
        self._step_timer = self.create_timer(self._period, self._step, clock=steady)
        self._diag_timer = self.create_timer(self._diagnostics_period,
                                             self._publish_diagnostics, clock=steady)
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        if self._plant.note:
            self.get_logger().info(self._plant.note)
        self.get_logger().info(
            f'simulating {self._task.name} on {engine_line(self._plant)} (dt '
            f'{self._task.dt} s, step every '
            f'{self._period:.4g} s, process noise {self._process_noise:g}'
            f"{', publishing /clock' if self._publish_clock else ''}; "
            f'{robot_description.joints_line(self._task)}); recording to '
            f'{self._bag_path or "nothing"}')

    # ------------------------------------------------------------------ parameters

    def _declare_parameters(self) -> None:
        p = simulator_parameters.declare(self)
        self._task: tasks.Task = p.task
        self._task_noise = p.task_noise
        self._seed = p.seed
        self._bag_path = p.bag_path
        self._plans_every = p.record_plans_every
        self._wait_for_planner = p.wait_for_planner
        self._diagnostics_period = p.diagnostics_period
        self._publish_clock = p.publish_clock
        self._command_format = p.command_format
        self._plant = make_plant(p.task, p.engine, seed=p.seed,
                                 timestep=p.mujoco_timestep or None,
                                 integrator_name=p.mujoco_integrator, **p.mismatch)
        self._set_process_noise(p.process_noise)
        self._control_source = p.control_source
        self._markers_rate = p.robot_markers_rate
        self._policy = PolicySource(p.task, p.policy_timeout, p.policy_future_tolerance)
        self._commands = CommandSource(self._task, COMMAND_TYPES[p.command_format],
                                       p.command_timeout, self.get_logger())
        self._x_stamp: int | None = None
        self._period: float = p.task.dt / p.time_scale
        self._dt_ns = int(round(p.task.dt * 1e9))
        self._x = p.x0
        self._zero = np.zeros(p.task.nu)
        self._u_applied = self._zero
        self._steps = 0
        self._diagnostics_sent = 0
        self._sent_level = 'OK'  # its level at the start (no command yet): the timer sends it
        self._nonfinite = 0
        self._rate_mark = (time.monotonic(), 0)
        self._step_rate = 0.0

    def now_ns(self) -> int:
        """The node's time in ns: the plant time with ``publish_clock``, else the node clock."""
        if self._publish_clock:
            return simulator_parameters.CLOCK_START_NS + self._steps * self._dt_ns
        return self.get_clock().now().nanoseconds

    def _set_process_noise(self, value: float) -> None:
        """Plant noise ``value I``; the task's own matrix while ``value`` is its default."""
        self._process_noise = value
        cov = value * np.eye(self._task.nx)
        if value == float(self._task_noise[0, 0]):
            cov = self._task_noise
        self._task = self._task.with_options(process_noise=cov)
        self._plant.set_process_noise(cov)

    def _validate_parameters(self, parameters: Sequence[Parameter]) -> SetParametersResult:
        reason = validate({p.name: p.value for p in parameters}, simulator_parameters.BY_NAME)
        return SetParametersResult(successful=reason is None, reason=reason or '')

    def _apply_parameters(self, parameters: Sequence[Parameter]) -> None:
        with self._lock:
            for p in parameters:
                if p.name == 'process_noise':
                    self._set_process_noise(float(p.value))
                elif p.name == 'command_timeout':
                    self._commands.command_timeout = float(p.value)
                elif p.name == names.CONTROL_SOURCE:
                    self._control_source = str(p.value)
                elif p.name == names.POLICY_TIMEOUT:
                    self._policy.executor.policy_timeout = float(p.value)
                elif p.name == names.POLICY_FUTURE_TOLERANCE:
                    self._policy.executor.future_tolerance = float(p.value)
                elif p.name == simulator_parameters.ROBOT_MARKERS_RATE:
                    self._markers_rate = float(p.value)
                    if self._robot_markers is not None:
                        self._robot_markers.rate = self._markers_rate
        self.get_logger().info('parameters changed: ' + ', '.join(
            f'{p.name}={p.value}' for p in parameters))
        self._record_parameters()

    def _record_parameters(self) -> None:
        if self._recorder is not None:
            self._recorder.add_metadata(names.SIMULATOR_PARAMETERS, parameter_record(
                self, self._task, self._task.dt if self._publish_clock else self._period,
                self._command_format, self.now_ns(), self._plant.info()))

    # ------------------------------------------------------------------ commands

    def _on_command(self, data: bytes, info: dict[str, Any]) -> None:
        self._commands.receive(data, self.now_ns())

    # ------------------------------------------------------------------ stepping

    def _fetch_planner_parameters(self) -> None:
        """Record the planner's parameters (``i2c_ros.planner_parameters``) for replay.

        Asks ``planner_node`` (in this node's namespace) through its parameter services,
        without blocking the step; tried at every step until the services are discovered,
        for at most ``PARAMETER_FETCH_S``.
        """
        if self._recorder is None or self._fetch_until is None:
            return
        if self._recorder.fetch_parameters(names.PLANNER_NODE, names.PLANNER_PARAMETERS):
            self._fetch_until = None
        elif time.monotonic() > self._fetch_until:
            self._fetch_until = None
            self.get_logger().info('planner parameter services not found; not recorded')

    def _planner_matched(self) -> bool:
        """The planner is matched: it takes ``state``, it publishes ``command``.

        When recording, also every recorded topic's publishers known to the graph are
        matched by this node's subscription (so the bag has the planner's first plan and
        status), for at most ``RECORDING_MATCH_S`` after the first two: a publisher of
        incompatible QoS must not hold the plant forever.
        """
        if not (self._state_pub.get_subscription_count() > 0
                and self.count_publishers(self._command_topic) > 0
                and self._clock_matched()):
            self._matched_at = None
            return False
        if self._recorder is None:
            return True
        now = time.monotonic()
        if self._matched_at is None:
            self._matched_at = now
        if now - self._matched_at > RECORDING_MATCH_S:
            return True
        return all(sub.get_publisher_count() >= self.count_publishers(sub.topic_name)
                   for sub in self.subscriptions)

    def _clock_matched(self) -> bool:
        """Every ``/clock`` reader the graph knows is matched (always, without ``publish_clock``).

        A planner under ``use_sim_time`` refuses states until its clock is set; a state that
        overtakes the first ``/clock`` it can hear would be refused (docs/nodes.md, "Stamp
        trust"), so the plant is held until the planner's clock reader is matched.
        """
        if self._clock_pub is None:
            return True
        return self._clock_pub.get_subscription_count() >= self.count_subscribers(names.CLOCK_TOPIC)

    def _publish_clock_now(self) -> None:
        if self._clock_pub is not None:
            self._clock_pub.publish(ClockMsg(clock=ns_to_stamp(self.now_ns())))

    def _step(self) -> None:
        if self._wait_for_planner:
            self._publish_clock_now()
            if not self._planner_matched():
                return
            self._wait_for_planner = False
            self.get_logger().info('planner matched; stepping')
            self._fetch_until = time.monotonic() + PARAMETER_FETCH_S
            if self._clock_pub is not None:
                return  # this tick's /clock reaches the matched readers before the first state
        self._fetch_planner_parameters()
        tick = time.monotonic_ns()
        if self._first_tick_ns is None:
            until = self._step_timer.time_until_next_call()
            if not self._start_deferred and until is not None and until < self._period * 0.5e9:
                self._start_deferred = True  # once: a late call, the next one imminent
                return
            self._first_tick_ns = tick - int(self._period * 1e9)
        due = int((tick - self._first_tick_ns) / (self._period * 1e9)) - self._steps
        if self._publish_clock:
            due = 1  # on its own clock a late tick slows the plant time, not the plant
        applied = []
        with self._lock:
            policy = self._control_source == names.CONTROL_SOURCE_POLICY
            u = self._zero if policy else self._commands.command(self.now_ns())
            x = self._x
            stamp = self.now_ns() if self._x_stamp is None else self._x_stamp
            for i in range(min(max(due, 1), MAX_CATCH_UP)):
                if policy:  # the state's own stamp: the step the planner would answer
                    state_ns = stamp + i * (self._dt_ns if self._publish_clock
                                            else int(self._period * 1e9))
                    u, _ = self._policy.command(x, state_ns)
                    applied.append((state_ns, u))
                self._u_applied = u
                x = self._plant.step(x, u)
                self._steps += 1
            if due > MAX_CATCH_UP:
                self._first_tick_ns += int((due - MAX_CATCH_UP) * self._period * 1e9)
            if due > 1:
                self._catch_up_steps += min(due, MAX_CATCH_UP) - 1
            if not np.all(np.isfinite(x)):
                self._nonfinite += 1
                self.get_logger().error('plant state became non-finite; state kept',
                                        throttle_duration_sec=1.0)
                x = self._x
            self._x = x
            self._states_published += 1
            sequence = self._states_published
        now_ns = self.now_ns()
        self._x_stamp = now_ns
        self._publish_clock_now()
        if self._recorder is not None:
            for state_ns, u in applied:
                self._policy.record(self._recorder, u, state_ns, now_ns)
        msg = state_to_msg(self._task, x, now_ns)
        self._state_pub.publish(msg)
        if self._recorder is not None:
            self._recorder.write(self._state_topic, serialize(msg), now_ns, now_ns,
                                 sequence=sequence)
        if self._robot_markers is not None:
            self._robot_markers.step(x, self._steps, now_ns)
        if self._status()[0] != self._sent_level:  # a new level goes out at once
            self._publish_diagnostics()

    def counters(self) -> dict[str, Any]:
        """Return the simulator's counters and current input and state."""
        commands = self._commands.counters(self.now_ns())
        with self._lock:
            return {
                'task': self._task.name,
                'steps': self._steps,
                'sim_time': self._steps * self._task.dt,
                'state_published': self._states_published,
                **commands,
                names.CONTROL_SOURCE: self._control_source,
                'input': [float(v) for v in self._u_applied],
                'state': [float(v) for v in self._x],
                'nonfinite_steps': self._nonfinite,
                'catch_up_steps': self._catch_up_steps,
                'diagnostics_published': self._diagnostics_sent,
                'process_noise': self._process_noise,
                'robot_markers_sent': 0 if self._robot_markers is None
                else self._robot_markers.sent,
                **self._policy.counters(),
            }

    def _status(self) -> tuple[str, str]:
        """The level and text of the status: of the held commands, or of the policies."""
        if self._control_source == names.CONTROL_SOURCE_POLICY:
            return self._policy.status()
        return self._commands.status(self.now_ns())

    def _publish_diagnostics(self) -> None:
        values = self.counters()
        now = time.monotonic()
        mark_time, mark_steps = self._rate_mark
        if now > mark_time:
            self._step_rate = (values['steps'] - mark_steps) / (now - mark_time)
        self._rate_mark = (now, values['steps'])
        values['step_rate'] = round(self._step_rate, 3)
        values['expected_rate'] = round(1.0 / self._period, 3)
        values['bag_path'] = self._bag_path or ''
        if self._recorder is not None:
            values['recorded_messages'] = sum(self._recorder.message_counts().values())
        level, text = self._status()
        self._sent_level = level
        with self._lock:
            self._diagnostics_sent += 1
        values['diagnostics_published'] = self._diagnostics_sent
        self._diag_pub.publish(diagnostics_to_msg(
            names.SIMULATOR_STATUS, f'i2c_ros/{self._task.name}', level, text, values,
            self.now_ns()))
        if self._recorder is not None:
            self._recorder.flush_if_due()

    @property
    def bag_path(self) -> str:
        """Return the file being recorded to (``''`` if recording is disabled)."""
        return self._bag_path or ''

    def stop_stepping(self) -> None:
        """Cancel the step and diagnostics timers (subscriptions keep recording)."""
        self._step_timer.cancel()
        self._diag_timer.cancel()

    def close(self) -> None:
        """Stop stepping, write the summary record and finalise the bag. Idempotent."""
        if self._closed:
            return
        self._closed = True
        self.stop_stepping()
        recorder, summary = self._recorder, self.counters()
        if recorder is not None and not recorder.closed:
            summary['recorded'] = recorder.message_counts()
            recorder.close(names.SIMULATOR_SUMMARY, summary)
            self.get_logger().info(f'bag {recorder.path} closed: {summary["recorded"]}')
        self.get_logger().info(f"stopped after {summary['steps']} steps, "
                               f"{summary[names.REJECTED_COMMANDS]} rejected commands")


def main(args: list[str] | None = None) -> int:
    """Run ``simulator_node`` until SIGINT or SIGTERM; finalise the bag and return 0.

    ``--help`` prints every parameter and returns 0 without starting ROS
    (:mod:`i2c_ros.ros.node_main`).
    """
    return node_main.run(NODE_NAME, args, _session)


@contextlib.contextmanager
def _session(stop: threading.Event) -> Iterator[Spin]:
    """The simulator's process: its node on one executor.

    Once stepping stops, what is already on its way (its own last status included) is
    recorded for :data:`DRAIN_SECONDS`; then the bag is finalised.
    """
    node: SimulatorNode | None = None
    executor = SingleThreadedExecutor()
    try:
        try:
            node = SimulatorNode()
        except (ValueError, OSError, ParameterException) as err:
            raise StartError(str(err)) from None
        executor.add_node(node)
        yield Spin(executor)
        node.stop_stepping()
        node_main.drain(executor, DRAIN_SECONDS)
    finally:
        if node is not None:
            node.close()
            executor.remove_node(node)
            node.destroy_node()
        executor.shutdown()


if __name__ == '__main__':
    sys.exit(main())
