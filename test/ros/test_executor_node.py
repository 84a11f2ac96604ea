"""executor_node over rclpy and DDS: every state answered from the held policy, the
timeouts and bad states, the lifecycle, and the pendulum closed loop through it."""
from __future__ import annotations

import math
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from interface_helpers import (
    PENDULUM,
    PENDULUM_CONFIG,
    Lifecycle,
    PendulumDriver,
    start_executor,
    start_planner,
    upright_at_end,
    wait_log,
)
from lifecycle_msgs.msg import Transition
from std_msgs.msg import Float64MultiArray

from i2c_ros.ros.conversions import policy_to_msg
from i2c_ros.ros.qos import POLICY_QOS
from i2c_ros.wire import names
from i2c_ros.wire.policy_message import PolicyMessage, encode

pytestmark = pytest.mark.ros

K_GAIN = np.array([[-1.0, -0.5]])
K_FF = 0.3
FAST = ('diagnostics_period:=0.2', 'realtime_priority:=0')


def _policy(origin_ns: int, steps: int = 200) -> PolicyMessage:
    """A pendulum policy ``u = 0.3 + K x`` at every step, no gate, the task's limits."""
    nx, nu = PENDULUM.nx, PENDULUM.nu
    return PolicyMessage(
        origin_ns=origin_ns, dt_ns=int(round(PENDULUM.dt * 1e9)),
        k=np.full((steps, nu), K_FF), K=np.repeat(K_GAIN[None], steps, axis=0),
        mx=np.zeros((steps, nx)), Sigma=np.zeros((steps, nu, nu)),
        mu=np.zeros((steps, nu)), Su=np.zeros((steps, nu, nu)),
        u_min=np.asarray(PENDULUM.u_min, dtype=float),
        u_max=np.asarray(PENDULUM.u_max, dtype=float))


class Statuses:
    """The executor's last ``i2c_executor`` status values, as numbers where they are."""

    def __init__(self, ros) -> None:
        self.values: dict[str, str] = {}
        ros.node.create_subscription(DiagnosticArray, names.DIAGNOSTICS_TOPIC,
                                     self._on, 10)

    def _on(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name == names.EXECUTOR_STATUS:
                self.values = {v.key: v.value for v in status.values}

    def number(self, key: str) -> float:
        return float(self.values.get(key, 'nan'))


def _publish_states(ros, driver: PendulumDriver, xs: list[np.ndarray]) -> list[int]:
    """Publish the states ``xs`` one ``dt`` apart, stamped now; their stamps."""
    stamps = []
    for x in xs:
        stamps.append(time.time_ns())
        driver.pub.publish(driver.message(x, stamps[-1]))
        ros.spin_for(PENDULUM.dt)
    return stamps


def _answers(driver: PendulumDriver, stamps: list[int]) -> list[list[float]]:
    """The efforts of the commands stamped with each of ``stamps`` (the state's stamp)."""
    by_stamp: dict[int, list[float]] = {}
    for c in driver.commands:
        ns = c.header.stamp.sec * 1_000_000_000 + c.header.stamp.nanosec
        by_stamp.setdefault(ns, []).extend(c.effort)
    return [by_stamp.get(ns, []) for ns in stamps]


def test_every_state_is_answered_from_the_policy_and_none_from_a_stale_one(ros, processes):
    proc = start_executor(processes, *FAST, 'policy_timeout:=0.6', 'state_timeout:=0.3')
    driver = PendulumDriver(ros)
    statuses = Statuses(ros)
    pub_policy = ros.node.create_publisher(Float64MultiArray, names.POLICY_TOPIC, POLICY_QOS)
    wait_log(ros, processes, proc, 'ready')
    assert ros.spin_until(lambda: driver.pub.get_subscription_count() > 0
                          and pub_policy.get_subscription_count() > 0, 20.0)
    ros.spin_for(0.5)  # the executor's side of the match
    rng = np.random.default_rng(0)
    early = _publish_states(ros, driver, [rng.normal(size=2) for _ in range(5)])
    ros.spin_for(0.2)
    assert _answers(driver, early) == [[]] * 5, 'a command before any policy (start_output none)'

    pub_policy.publish(policy_to_msg(encode(_policy(time.time_ns()))))
    ros.spin_for(0.1)
    xs = [rng.normal(size=2) for _ in range(8)]
    executed = _publish_states(ros, driver, xs)
    ros.spin_until(lambda: all(_answers(driver, executed)), 5.0)
    expected = [[float(np.clip(K_FF + K_GAIN[0] @ x, PENDULUM.u_min[0], PENDULUM.u_max[0]))]
                for x in xs]
    answers = _answers(driver, executed)
    assert [len(a) for a in answers] == [1] * len(xs), 'not one command per state'
    assert answers == [pytest.approx(e, abs=1e-12) for e in expected]

    ros.spin_for(0.7)  # past policy_timeout after the policy's start stamp
    late = _publish_states(ros, driver, [rng.normal(size=2) for _ in range(5)])
    ros.spin_until(lambda: all(_answers(driver, late)), 5.0)
    assert _answers(driver, late) == [[0.0]] * 5, 'a command from a policy past policy_timeout'

    bad = time.time_ns()
    driver.pub.publish(driver.message(np.array([math.nan, 0.0]), bad))
    ros.spin_for(0.5)  # past state_timeout: the zero effort of the watchdog too
    assert _answers(driver, [bad]) == [[]], 'a bad state was answered'
    assert all(np.all(np.isfinite(c.effort)) for c in driver.commands)
    watchdog = [c for c in driver.commands if c.header.stamp.sec * 10 ** 9
                + c.header.stamp.nanosec > bad]
    assert watchdog and all(c.effort[0] == 0.0 for c in watchdog)
    assert ros.spin_until(lambda: statuses.number('rejected_states') == 1.0, 5.0), \
        statuses.values
    assert statuses.number('commands') == len(xs)
    assert statuses.number('zero_commands') == 5
    assert statuses.number('accepted_policies') == 1
    assert statuses.number('timeouts') >= 1
    p50 = statuses.number(names.COMMAND_LATENCY_MS_P50)
    p99 = statuses.number(names.COMMAND_LATENCY_MS_P99)
    assert 0.0 < p50 <= p99 < 1000.0
    assert processes.stop(proc) == 0
    assert 'Traceback' not in processes.log(proc)


def test_lifecycle_transitions_and_the_safe_output(ros, processes):
    proc = start_executor(processes, *FAST, 'autostart:=false', 'inactive_output:=zero')
    life = Lifecycle(ros, f'/{names.EXECUTOR_NODE}')
    driver = PendulumDriver(ros)
    pub_policy = ros.node.create_publisher(Float64MultiArray, names.POLICY_TOPIC, POLICY_QOS)
    assert life.wait(), processes.log(proc)
    assert life.state() == 'unconfigured'
    assert life.transition(Transition.TRANSITION_ACTIVATE) is False

    assert life.transition(Transition.TRANSITION_CONFIGURE)
    assert life.state() == 'inactive'
    assert ros.spin_until(lambda: driver.pub.get_subscription_count() > 0
                          and pub_policy.get_subscription_count() > 0, 20.0)
    ros.spin_for(0.5)
    pub_policy.publish(policy_to_msg(encode(_policy(time.time_ns()))))
    x = np.array([0.2, 0.0])
    _publish_states(ros, driver, [x] * 5)
    ros.spin_for(0.2)
    assert not driver.commands, 'an inactive executor commanded'

    assert life.transition(Transition.TRANSITION_ACTIVATE)
    assert life.state() == 'active'
    _publish_states(ros, driver, [x] * 5)
    ros.spin_for(0.2)
    assert not driver.commands, 'a policy from before the activation was executed'
    pub_policy.publish(policy_to_msg(encode(_policy(time.time_ns()))))
    ros.spin_for(0.1)
    _publish_states(ros, driver, [x] * 5)
    assert ros.spin_until(lambda: len(driver.commands) >= 5, 5.0)
    assert driver.commands[-1].effort[0] == pytest.approx(K_FF + K_GAIN[0] @ x)

    assert life.transition(Transition.TRANSITION_DEACTIVATE)
    ros.spin_for(0.3)
    assert driver.commands[-1].effort[0] == 0.0  # inactive_output zero
    count = len(driver.commands)
    _publish_states(ros, driver, [x] * 5)
    ros.spin_for(0.2)
    assert len(driver.commands) == count, 'commands after deactivate'

    assert life.transition(Transition.TRANSITION_CLEANUP)
    assert life.state() == 'unconfigured'
    assert ros.spin_until(lambda: driver.pub.get_subscription_count() == 0, 10.0)
    assert life.transition(Transition.TRANSITION_CONFIGURE)
    assert life.transition(Transition.TRANSITION_ACTIVE_SHUTDOWN) is False  # not active
    assert life.transition(Transition.TRANSITION_INACTIVE_SHUTDOWN)
    assert proc.wait(timeout=20) == 0
    log = processes.log(proc)
    assert 'Traceback' not in log and 'cleaned up' in log


def test_the_pendulum_swings_up_through_the_executor(ros, processes):
    """The planner's policy executed by executor_node closes the loop of the test's
    pendulum; the planner's own commands go to a topic no one drives from."""
    planner = start_planner(processes, params_file=PENDULUM_CONFIG,
                            remaps=('command:=planner_command',))
    executor = start_executor(processes, *FAST)
    driver = PendulumDriver(ros)
    statuses = Statuses(ros)
    wait_log(ros, processes, executor, 'ready')
    wait_log(ros, processes, planner, 'ready', timeout=300.0)
    assert ros.spin_until(lambda: driver.pub.get_subscription_count() >= 2, 20.0)
    ros.spin_for(0.5)
    states: list = []
    original = driver.pub.publish

    def publish(msg) -> None:
        states.append(msg)
        original(msg)
    driver.pub.publish = publish
    driver.drive(8.0)
    ros.spin_for(0.5)
    assert upright_at_end(states), [s.position[0] for s in states[-5:]]
    assert ros.spin_until(lambda: statuses.number('commands') > 100, 5.0), statuses.values
    answered = statuses.number('commands') + statuses.number('zero_commands')
    assert statuses.number('states') - answered <= 3  # the states before the first policy
    assert statuses.number('zero_commands') == 0
    assert processes.stop(executor) == 0
    assert processes.stop(planner) == 0
