"""The stamp-trust rule (:mod:`i2c_ros.wire.stamps`) over real DDS: no single message, whatever
its stamp, takes control away for longer than ``state_timeout``; the simulator applies no
stale command and inherits nothing from a command's stamp; after its state timeout the
planner sends no command from the plan of before it."""
from __future__ import annotations

import time

import numpy as np
import pytest
from test_planner_node import PENDULUM, Client, start_planner
from test_simulator_node import Peer
from trajectory_msgs.msg import JointTrajectory

from i2c_ros.ros.conversions import command_to_msg, state_to_msg
from i2c_ros.wire.decode import stamp_to_ns

pytestmark = pytest.mark.ros
STATE_TIMEOUT = 0.4  # start_planner's


def test_no_single_state_stamp_takes_control_away(ros, processes):
    proc = start_planner(processes)
    client = Client(ros)
    client.wait_ready(proc, processes)
    x = client.drive(0.6)
    now = time.time_ns()
    bad_stamps = {
        'far future': now + 1000 * 10**9,
        'another clock ahead (10 s)': now + 10 * 10**9,
        'just past the tolerance': now + 300_000_000,
        'zero': 0,
        'sim time of another node (5 s)': 5 * 10**9,
    }
    good_published: list[int] = []
    for stamp in bad_stamps.values():
        client.state_pub.publish(state_to_msg(PENDULUM, x, stamp))
        end = time.monotonic() + 0.5
        while time.monotonic() < end:  # good states go on at once
            u = np.array(client.commands[-1].effort) if client.commands else np.zeros(1)
            x = PENDULUM.dynamics(x[None], u[None])[0]
            good_published.append(time.time_ns())
            client.state_pub.publish(state_to_msg(PENDULUM, x, good_published[-1]))
            ros.spin_for(PENDULUM.dt)
    ros.spin_for(0.15)  # less than state_timeout: no timeout at the end either
    values = client.last_values()
    stamps = [stamp_to_ns(c.header.stamp) for c in client.commands]
    assert not set(stamps) & set(bad_stamps.values())
    answered = sorted(set(stamps) & set(good_published))
    gaps = np.diff([good_published[0], *answered]) * 1e-9
    assert gaps.max() < STATE_TIMEOUT, f'control lost for {gaps.max():.3f} s'
    assert len(answered) >= 0.9 * len(good_published)
    assert int(values['timeouts']) == 0
    assert int(values['rejected_states']) >= len(bad_stamps)
    log = processes.log(proc)
    assert 'ahead of this node clock' in log and 'Traceback' not in log
    assert processes.stop(proc) == 0


def test_the_simulator_applies_no_stale_or_future_command(ros, processes, tmp_path):
    proc = processes.simulator('task:=pendulum', 'command_timeout:=0.5',
                               'diagnostics_period:=0.1', f'bag_path:={tmp_path / "s.mcap"}')
    peer = Peer(ros)
    peer.wait_ready(proc, processes)

    def send(effort: float, stamp: int) -> None:
        peer.command.publish(command_to_msg(PENDULUM, np.array([effort]), stamp))

    def held(value: float) -> bool:
        return peer.status.get('input') == repr(value)

    send(1.0, time.time_ns())
    assert ros.spin_until(lambda: held(1.0), 3.0), peer.status
    for effort, stamp in ((-1.0, time.time_ns() - 2 * 10**9),  # stale (a stalled planner)
                          (2.0, time.time_ns() + 100 * 10**9)):  # another clock
        send(effort, stamp)
        ros.spin_for(0.25)
        send(1.0, time.time_ns())
        ros.spin_for(0.05)  # read before the next: the plant's reader keeps the newest only
    assert ros.spin_until(lambda: peer.status.get('untrusted_command_stamps') == '2', 3.0)
    assert held(1.0), peer.status
    send(0.5, 0)  # unstamped: taken, timed from its receipt
    assert ros.spin_until(lambda: held(0.5), 3.0), peer.status
    received = time.monotonic()
    assert ros.spin_until(lambda: peer.status.get('timed_out') == 'true', 3.0)
    assert 0.4 < time.monotonic() - received < 1.0
    assert peer.status['rejected_commands'] == '2'
    assert processes.stop(proc) == 0
    assert 'Traceback' not in processes.log(proc)


def test_after_a_state_timeout_no_command_comes_from_the_old_plan(ros, processes):
    proc = start_planner(processes)
    client = Client(ros)
    plan_stamps: list[int] = []
    ros.node.create_subscription(JointTrajectory, 'plan',
                                 lambda m: plan_stamps.append(stamp_to_ns(m.header.stamp)), 10)
    client.wait_ready(proc, processes)
    client.drive(1.0)
    ros.spin_for(1.0)  # no state: the timeout output (zero effort)
    assert int(client.last_values()['timeouts']) == 1
    resumed = time.time_ns()
    client.drive(1.0)  # a new episode from the hanging state
    answers = [stamp_to_ns(c.header.stamp) for c in client.commands
               if stamp_to_ns(c.header.stamp) > resumed and any(c.effort)]
    assert answers, 'no command after the timeout'
    assert min(answers) >= min(s for s in plan_stamps if s > resumed)  # the cold plan's
    assert processes.stop(proc) == 0
