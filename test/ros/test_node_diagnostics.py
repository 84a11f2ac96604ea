"""Both nodes' ``/diagnostics`` rate: every ``diagnostics_period`` s, and a new level at once.

The period is set to 5 s here, so that a status which arrives within a fraction of a second
of a level change can only be the one sent at once, and a few seconds of replanning at
20 Hz (or stepping at 20 Hz) give at most one periodic status.
"""
from __future__ import annotations

import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from interface_helpers import PENDULUM, PendulumDriver, start_planner, wait_log
from sensor_msgs.msg import JointState

from i2c_ros.ros.conversions import command_to_msg
from i2c_ros.ros.qos import DIAGNOSTICS_QOS
from i2c_ros.wire import names

pytestmark = pytest.mark.ros
PERIOD = 5.0
OK, WARN = 0, 1
"""``DiagnosticStatus`` levels as numbers (the message's constants are bytes)."""


class Statuses:
    """The statuses named ``name`` heard on ``/diagnostics``, with their arrival times."""

    def __init__(self, ros, name: str) -> None:
        self.name = name
        self.heard: list[tuple[float, int]] = []
        self.values: list[dict[str, str]] = []
        ros.node.create_subscription(DiagnosticArray, names.DIAGNOSTICS_TOPIC, self._on,
                                     DIAGNOSTICS_QOS)

    def _on(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name == self.name:
                level = status.level
                self.heard.append((time.monotonic(),
                                   level[0] if isinstance(level, bytes) else int(level)))
                self.values.append({kv.key: kv.value for kv in status.values})

    def since(self, t: float) -> list[int]:
        """The levels heard after ``t`` (monotonic seconds)."""
        return [level for at, level in self.heard if at > t]


def test_planner_statuses_are_throttled_and_a_new_level_goes_out_at_once(ros, processes):
    proc = start_planner(processes, 'warmup_iterations:=40', 'state_timeout:=0.4',
                         f'diagnostics_period:={PERIOD}')
    statuses = Statuses(ros, names.PLANNER_STATUS)
    driver = PendulumDriver(ros)
    wait_log(ros, processes, proc, 'ready')
    start = time.monotonic()
    x = driver.drive(3.0)
    assert driver.commands, 'the planner did not answer'
    during = len(statuses.since(start))

    last_state = time.monotonic()
    assert ros.spin_until(lambda: WARN in statuses.since(last_state), 2.0)
    i, warned = next((i, at) for i, (at, level) in enumerate(statuses.heard)
                     if at > last_state and level == WARN)
    assert warned - last_state < 0.4 + 0.5  # the state timeout, then at once
    replans = int(statuses.values[i][names.REPLANS])
    assert replans >= 10 and during <= 2, (replans, during)  # not a status per replan

    resumed = time.monotonic()
    driver.drive(1.0, x)
    back = [at for at, level in statuses.heard if at > resumed and level == OK]
    assert back and back[0] - resumed < 1.0  # the cold replan's OK, at once
    assert processes.stop(proc) == 0


def test_simulator_statuses_are_throttled_and_a_command_timeout_goes_out_at_once(
        ros, processes):
    proc = processes.simulator('task:=pendulum', "bag_path:=''", 'command_timeout:=0.3',
                               f'diagnostics_period:={PERIOD}')
    statuses = Statuses(ros, names.SIMULATOR_STATUS)
    commands = ros.node.create_publisher(JointState, names.COMMAND_TOPIC, 10)
    assert ros.spin_until(lambda: statuses.heard and commands.get_subscription_count() > 0,
                          30.0), processes.log(proc)[-2000:]
    quiet = time.monotonic()
    ros.spin_for(2.0)
    assert len(statuses.since(quiet)) <= 1  # 40 steps, at most one periodic status

    sent = time.monotonic()
    commands.publish(command_to_msg(PENDULUM, np.array([0.5]), time.time_ns()))
    assert ros.spin_until(lambda: WARN in statuses.since(sent), 2.0)
    warned = next(at for at, level in statuses.heard
                  if at > sent and level == WARN)
    assert warned - sent < 0.3 + 0.4  # the command timeout, then at once
    assert processes.stop(proc) == 0
