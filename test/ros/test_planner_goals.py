"""planner_node over real DDS: goal topics, live cost weights, the safe start, effort offset.

The test publishes the states itself (a robot standing still, or drifting slowly, stamped
with the current time) and compares what the planner sends with the ROS-free core run
offline on the same states: the first plan of a start solved from the received state
(:meth:`RecedingHorizon.first_plan`), the start outputs of :mod:`i2c_ros.planner.start`
and the gravity torque of :mod:`i2c_ros.tasks.robots.kinematics`.
"""
from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from interface_helpers import REPO, Lifecycle, PendulumDriver, start_planner, wait_log
from lifecycle_msgs.msg import Transition
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from i2c_ros import tasks
from i2c_ros.planner.receding_horizon import Plan, RecedingHorizon
from i2c_ros.planner.start import gravity_output, hold_output
from i2c_ros.ros import parameters
from i2c_ros.ros.conversions import state_to_msg
from i2c_ros.ros.qos import reliable
from i2c_ros.tasks.robots.kinematics import gravity_torque
from i2c_ros.wire.decode import command_from_msg, stamp_to_ns

pytestmark = pytest.mark.ros
UR5_CONFIG = REPO / 'config' / 'ur5_reach.yaml'
PLANNER = '/planner_node'
STILL = 0.01
"""Largest change (rad) of the planned joint positions between two replans of a settled
plan: a robot standing still, one replan per state, states 5 steps apart (offline: below
1e-6 after 15 replans)."""
JUMP = 0.08
"""Smallest change (rad) a new position weight or goal makes there (offline: 0.25)."""
STEADY = 0.1
"""Seconds between two states of the settled-plan test: 5 steps of ur5_reach."""


@pytest.fixture(scope='module')
def ur5() -> tasks.Task:
    return tasks.make('ur5_reach')


def _value(value: object) -> ParameterValue:
    if isinstance(value, str):
        return ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value)
    return ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=float(value))


def _pose(position, orientation=(0.0, 0.0, 0.0, 0.0), frame_id: str = '') -> PoseStamped:
    msg = PoseStamped()
    msg.header.frame_id = frame_id
    p, q = msg.pose.position, msg.pose.orientation
    p.x, p.y, p.z = (float(v) for v in position)
    q.x, q.y, q.z, q.w = (float(v) for v in orientation)
    return msg


def _joints(positions: dict[str, float]) -> JointState:
    return JointState(name=list(positions), position=[float(v) for v in positions.values()])


class Robot:
    """The test's side: states out; commands, plans and planner statuses in; parameters."""

    def __init__(self, ros, task: tasks.Task) -> None:
        self.ros, self.task = ros, task
        node = ros.node
        self.commands: dict[int, np.ndarray] = {}
        self.arrived: dict[int, int] = {}
        """Wall time (ns) each command arrived, by its stamp."""
        self.plans: list[JointTrajectory] = []
        self.plan_arrived: list[int] = []
        self.status: list[dict[str, str]] = []
        self.sent: dict[int, np.ndarray] = {}
        node.create_subscription(JointState, 'command', self._on_command, 100)
        node.create_subscription(JointTrajectory, 'plan', self._on_plan, 50)
        node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics, 50)
        self.state_pub = node.create_publisher(JointState, 'state', 10)
        self.pose_pub = node.create_publisher(PoseStamped, 'goal_pose', reliable(10))
        self.joints_pub = node.create_publisher(JointState, 'goal_joints', reliable(10))
        self.set_cli = node.create_client(SetParameters, f'{PLANNER}/set_parameters')

    def _on_command(self, msg: JointState) -> None:
        stamp = stamp_to_ns(msg.header.stamp)
        self.commands[stamp] = command_from_msg(self.task, msg)
        self.arrived[stamp] = time.time_ns()

    def _on_plan(self, msg: JointTrajectory) -> None:
        self.plans.append(msg)
        self.plan_arrived.append(time.time_ns())

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        self.status += [{kv.key: kv.value for kv in s.values} for s in msg.status
                        if s.name == 'i2c_planner']

    def wait_ready(self, proc, processes) -> None:
        wait_log(self.ros, processes, proc, 'ready')
        ok = self.ros.spin_until(lambda: self.set_cli.service_is_ready()
                                 and self.state_pub.get_subscription_count() > 0
                                 and self.pose_pub.get_subscription_count() > 0
                                 and self.joints_pub.get_subscription_count() > 0, 60.0)
        assert ok, processes.log(proc)[-2000:]

    def stream(self, seconds: float, state: Callable[[int], np.ndarray],
               period: float | None = None) -> list[int]:
        """Publish ``state(k)`` stamped ``start + k period`` (default ``dt``), each at its
        stamp's wall time, for ``seconds``; returns the stamps sent."""
        period_ns = int(round((period or self.task.dt) * 1e9))
        start, stamps = time.time_ns(), []
        for k in range(int(round(seconds * 1e9 / period_ns))):
            stamp = start + k * period_ns
            self.ros.spin_until(lambda s=stamp: time.time_ns() >= s, 1.0)
            x = state(k)
            self.state_pub.publish(state_to_msg(self.task, x, stamp))
            self.sent[stamp] = x
            stamps.append(stamp)
        self.ros.spin_for(0.05)
        return stamps

    def set(self, name: str, value: object):
        request = SetParameters.Request(parameters=[Parameter(name=name, value=_value(value))])
        future = self.set_cli.call_async(request)
        assert self.ros.spin_until(future.done, 10.0), 'set_parameters unanswered'
        return future.result().results[0]

    def values(self) -> dict[str, str]:
        return self.status[-1] if self.status else {}

    def positions(self, i: int) -> np.ndarray:
        """The planned joint positions of plan ``i``, ``(points, n)``."""
        return np.array([p.positions for p in self.plans[i].points])

    def change(self, i: int) -> float:
        """Largest change of the planned positions from plan ``i - 1`` to plan ``i``."""
        return float(np.max(np.abs(self.positions(i) - self.positions(i - 1))))

    def answered(self, stamps: list[int]) -> list[int]:
        """Those of ``stamps`` that got a command."""
        return [s for s in stamps if s in self.commands]


def _options():
    values = {spec.name: spec.default for spec in parameters.PLANNER}
    values.update(yaml.safe_load(UR5_CONFIG.read_text())['planner_node']['ros__parameters'])
    return parameters.planner_options(values)


def _offline_first_plan(task: tasks.Task, x: np.ndarray, origin: int) -> Plan:
    return RecedingHorizon(task, _options()).first_plan(x, origin).plan


def test_the_pendulum_refuses_goals_and_weights_and_keeps_control(ros, processes):
    proc = start_planner(processes, 'warmup_iterations:=40', 'diagnostics_period:=0.05')
    robot = Robot(ros, tasks.pendulum())
    driver = PendulumDriver(ros)
    robot.wait_ready(proc, processes)
    x = driver.drive(0.5)
    robot.pose_pub.publish(_pose([0.1, 0.0, 0.5]))
    x = driver.drive(0.3, x)
    robot.joints_pub.publish(_joints({'pendulum': 0.0}))
    before = len(driver.commands)
    weight = robot.set('position_weight', 5.0)
    assert not weight.successful and 'no named cost weights' in weight.reason
    assert robot.set('position_weight', -1.0).successful  # the task's: nothing to change
    gravity = robot.set('start_output', 'gravity')
    assert not gravity.successful and 'no robot model' in gravity.reason
    driver.drive(0.7, x)
    values = robot.values()
    assert (values['rejected_goals'], values['goals']) == ('2', '0')
    assert values['goal'] == "the task's target" and values['goal_reached'] == 'false'
    efforts = np.array([c.effort[0] for c in driver.commands[before:]])
    assert efforts.size > 10 and np.all(np.isfinite(efforts))
    log = processes.log(proc)
    assert "refused a goal: task 'pendulum' takes no pose goal" in log
    assert 'Traceback' not in log
    assert processes.stop(proc) == 0


def _bad_goals(task: tasks.Task) -> list[tuple[str, object]]:
    """One goal of each kind the planner must refuse (the reason in a comment)."""
    names = list(task.joint_names)
    inside = {n: 0.1 for n in names}
    return [
        ('pose', _pose([np.nan, 0.2, 0.4])),                          # not finite
        ('pose', _pose([0.4, 0.2, 0.4], (0.0, 0.0, 0.5, 0.5))),       # not a unit quaternion
        ('pose', _pose([0.4, 0.2, 0.4], frame_id='camera')),          # a frame it cannot use
        ('pose', _pose([4.0, 0.0, 0.4])),                             # beyond reach
        ('joints', _joints({**inside, 'gripper': 0.0})),              # an unknown joint
        ('joints', _joints({n: 0.1 for n in names[:-1]})),           # a missing joint
        ('joints', _joints({**inside, 'elbow_joint': 4.0})),          # outside its limits
    ]


def test_ur5_refuses_bad_goals_takes_good_ones_and_replans_on_a_new_weight(
        ros, processes, ur5):
    # One replan per state, the states 5 steps apart: from a robot standing still the plan
    # settles (every replan shifts it by the same 5 steps), so a change stands out; without
    # predict_ahead, which would solve from where the plan's command moves a robot that here
    # does not move.
    proc = start_planner(processes, 'diagnostics_period:=0.1', 'replan_trigger:=state',
                         'predict_ahead:=false', params_file=UR5_CONFIG)
    robot = Robot(ros, ur5)
    robot.wait_ready(proc, processes)
    x = ur5.x0.copy()

    def still(seconds: float) -> None:
        robot.stream(seconds, lambda k: x, STEADY)

    still(3.0)
    assert len(robot.plans) > 15 and robot.change(-1) < STILL, 'the plan did not settle'
    settled, commands = len(robot.plans) - 1, len(robot.commands)

    for topic, msg in _bad_goals(ur5):
        (robot.pose_pub if topic == 'pose' else robot.joints_pub).publish(msg)
        still(0.3)
    values = robot.values()
    assert (values['rejected_goals'], values['goals']) == ('7', '0')
    assert values['goal'] == 'task: pose [0.450, 0.250, 0.450]'  # the task's, unchanged
    assert 0.0 <= float(values['planned_violation_max']) <= 1.0  # the newest plan's
    assert float(values['goal_error_m']) > 0.1 and values['goal_reached'] == 'false'
    after = [u for s, u in robot.commands.items() if s > max(robot.sent) - 1_500_000_000]
    assert len(robot.commands) - commands > 15 and np.all(np.isfinite(after))
    assert np.max(np.abs(robot.positions(-1) - robot.positions(settled))) < STILL
    assert 'refused a goal: goal position must be 3 finite numbers' in processes.log(proc)

    refused = robot.set('orientation_weight', 10.0)  # ur5_reach has no orientation feature
    assert not refused.successful and 'no orientation feature' in refused.reason
    refused = robot.set('position_weight', -0.5)
    assert not refused.successful and 'must be >= 0' in refused.reason
    assert robot.change(-1) < STILL
    before = len(robot.plans)
    assert robot.set('position_weight', 1000.0).successful
    still(0.5)
    # the next replan after the set (plans under way during the call are still the old)
    jumps = [robot.change(i) for i in range(before, min(before + 4, len(robot.plans)))]
    assert max(jumps) > JUMP, jumps

    target = {n: float(q) for n, q in zip(ur5.joint_names, x[:6], strict=True)}
    target['elbow_joint'] += 0.01
    robot.joints_pub.publish(_joints(target))
    still(0.6)
    values = robot.values()
    assert values['goals'] == '1' and values['goal'].startswith('joints shoulder_pan_joint')
    assert float(values['goal_error_rad']) == pytest.approx(0.01, abs=1e-6)
    assert values['goal_reached'] == 'true'  # within goal_tolerance_rad 0.05
    assert robot.set('goal_tolerance_rad', 0.005).successful
    still(0.3)
    assert robot.values()['goal_reached'] == 'false'

    before = len(robot.plans)
    robot.pose_pub.publish(_pose([0.4, 0.2, 0.5], frame_id='world'))
    still(0.6)
    values = robot.values()
    assert values['goals'] == '2' and values['goal'] == 'pose [0.400, 0.200, 0.500] in world'
    assert np.isfinite(float(values['goal_error_m']))
    assert max(robot.change(i) for i in range(before, before + 3)) > JUMP
    assert float(values['goal_latency_ms_p99']) < 1000.0
    assert 'Traceback' not in processes.log(proc)
    assert processes.stop(proc) == 0


MARGIN_NS = 20_000_000
"""Commands that arrive this close to a plan message are not sorted (the plan is swapped in
just before it is published)."""


def _start_phase(robot: Robot, x: np.ndarray, drift: float, seconds: float = 2.0
                 ) -> tuple[list[int], list[int], int]:
    """States from ``x`` (the first five at ``x``, then each position moving ``drift``
    per step) for ``seconds``. Returns the stamps answered before the first plan of the
    start arrived, those answered by that plan (arrived after it, before the next one)
    and the stamp of the state it was solved from."""
    plans = len(robot.plans)
    n = len(robot.task.joint_names)

    def state(k: int) -> np.ndarray:
        out = x.copy()
        out[:n] += drift * max(0, k - 5)
        return out

    stamps = robot.stream(seconds, state)
    assert len(robot.plans) > plans, 'no plan after the start'
    origin = stamp_to_ns(robot.plans[plans].header.stamp)
    assert origin in stamps
    first = robot.plan_arrived[plans]
    then = robot.plan_arrived[plans + 1] if len(robot.plans) > plans + 1 else 2 ** 63
    answered = robot.answered(stamps)
    return ([s for s in answered if robot.arrived[s] < first - MARGIN_NS],
            [s for s in answered if first + MARGIN_NS < robot.arrived[s] < then - MARGIN_NS],
            origin)


def _within_limits(task: tasks.Task, robot: Robot) -> bool:
    u = np.array(list(robot.commands.values()))
    return bool(np.all(u >= task.u_min - 1e-9) and np.all(u <= task.u_max + 1e-9))


def test_ur5_starts_from_the_received_state_with_each_start_output(ros, processes, ur5):
    # One replan a second: a start lasts until the first plan, and many commands of that
    # plan come before the next even when the cold first plan takes most of a period.
    proc = start_planner(processes, 'replan_rate:=1.0', 'diagnostics_period:=0.1',
                         'start_output:=none', params_file=UR5_CONFIG)  # the config: hold
    robot = Robot(ros, ur5)
    robot.wait_ready(proc, processes)
    far = ur5.x0.copy()
    far[:6] += 0.3  # 0.3 rad from q0 on every joint

    # start_output none: no command until the first plan, solved from the received state
    before, of_first, origin = _start_phase(robot, far, 0.0)
    assert before == [], 'a command came before the first plan'
    assert min(robot.arrived.values()) > robot.plan_arrived[0] - MARGIN_NS
    assert np.allclose(robot.plans[0].points[0].positions, far[:6], atol=5e-3)
    offline = _offline_first_plan(ur5, far, origin)
    assert len(of_first) >= 3
    for s in of_first:
        assert np.allclose(robot.commands[s], offline.act(far, s).u, rtol=1e-6, atol=1e-6)
    assert _within_limits(ur5, robot)

    # start_output hold, after a state timeout: the hold of the first state of the start
    assert robot.set('start_output', 'hold').successful
    ros.spin_for(1.0)
    held = far - np.r_[np.full(6, 0.1), np.zeros(6)]
    before, _, _ = _start_phase(robot, held, 0.002)
    assert len(before) >= 5
    hold = hold_output(ur5, held)
    for s in before:
        assert np.allclose(robot.commands[s], hold.act(0, robot.sent[s]).u, atol=1e-6)
    moved = [robot.sent[s] for s in before if not np.array_equal(robot.sent[s], held)]
    assert moved, 'the start ended before the state moved'
    assert not np.allclose(hold.act(0, moved[-1]).u, gravity_output(ur5, moved[-1]), atol=1e-3)

    # start_output gravity: the gravity torque at each state
    assert robot.set('start_output', 'gravity').successful
    ros.spin_for(1.0)
    before, _, _ = _start_phase(robot, far, -0.002)
    assert len(before) >= 5
    for s in before:
        assert np.allclose(robot.commands[s], gravity_output(ur5, robot.sent[s]), atol=1e-9)
    assert _within_limits(ur5, robot)

    # effort_offset gravity (at configure): every command less the gravity torque; the
    # commands of the first plan (start_output none: no others) against the offline plan
    lifecycle = Lifecycle(ros, PLANNER)
    assert lifecycle.wait()
    assert lifecycle.transition(Transition.TRANSITION_DEACTIVATE)
    assert lifecycle.transition(Transition.TRANSITION_CLEANUP)
    assert robot.set('effort_offset', 'gravity').successful
    assert robot.set('start_output', 'none').successful
    assert lifecycle.transition(Transition.TRANSITION_CONFIGURE)
    assert lifecycle.transition(Transition.TRANSITION_ACTIVATE)
    before, of_first, origin = _start_phase(robot, far, 0.0)
    assert before == []
    g = gravity_torque(ur5, far[:6])
    offline = _offline_first_plan(ur5, far, origin)
    assert len(of_first) >= 3
    for s in of_first:
        assert np.allclose(robot.commands[s] + g, offline.act(far, s).u, rtol=1e-6,
                           atol=1e-6)
    log = processes.log(proc)
    assert 'Traceback' not in log
    assert processes.stop(proc) == 0
