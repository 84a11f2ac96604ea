"""The simulator's held command: what it holds, saturates, refuses, and when it times out."""
from __future__ import annotations

import numpy as np
import pytest
from rclpy.logging import get_logger
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from i2c_ros import tasks
from i2c_ros.ros.command_source import CommandSource
from i2c_ros.ros.conversions import command_to_msg

S = 1_000_000_000
NOW = 100 * S


@pytest.fixture
def source() -> CommandSource:
    task = tasks.make('pendulum')
    return CommandSource(task, JointState, 0.5, get_logger('test_command_source'))


def send(source: CommandSource, u: list[float], stamp_ns: int, now_ns: int = NOW) -> None:
    msg = command_to_msg(source.task, np.array(u), stamp_ns)
    source.receive(serialize_message(msg), now_ns)


def test_zero_before_the_first_command_then_the_held_one(source: CommandSource) -> None:
    assert np.array_equal(source.command(NOW), [0.0])
    assert source.status(NOW) == ('OK', 'no command yet: zero input')
    send(source, [0.7], NOW)
    assert np.array_equal(source.command(NOW + S // 10), [0.7])
    assert source.counters(NOW)['accepted_commands'] == 1
    assert source.status(NOW) == ('OK', 'holding command')


def test_saturated_to_the_limits_and_counted(source: CommandSource) -> None:
    u_max = float(source.task.u_max[0])
    send(source, [10 * u_max], NOW)
    assert np.array_equal(source.command(NOW), [u_max])
    assert source.counters(NOW)['saturated_commands'] == 1


def test_bad_commands_neither_replace_nor_renew(source: CommandSource) -> None:
    send(source, [0.3], NOW)
    send(source, [0.1, 0.2], NOW + S // 10, NOW + S // 10)   # wrong size
    send(source, [0.9], NOW - 2 * S, NOW + S // 10)          # stamp older than the timeout
    source.receive(b'\x00\x01garbage', NOW + S // 10)         # undecodable
    counts = source.counters(NOW + S // 10)
    assert counts['rejected_commands'] == 3
    assert counts['untrusted_command_stamps'] == 1
    assert np.array_equal(source.command(NOW + S // 10), [0.3])
    # the timeout runs from the last valid command, not from the refused ones (their
    # receive time + 0.5 s is still ahead)
    assert np.array_equal(source.command(NOW + 55 * S // 100), [0.0])
    assert source.status(NOW + 55 * S // 100)[1].endswith('; 3 commands rejected')


def test_a_timeout_is_counted_once_and_a_new_command_ends_it(source: CommandSource) -> None:
    send(source, [0.4], NOW)
    later = NOW + S
    assert np.array_equal(source.command(later), [0.0])
    assert np.array_equal(source.command(later + 1), [0.0])
    assert source.counters(later)['command_timeouts'] == 1
    assert source.status(later)[0] == 'WARN'
    send(source, [0.2], later, later)
    assert np.array_equal(source.command(later), [0.2])
    assert source.counters(later)['timed_out'] is False


def test_no_timeout_when_it_is_zero(source: CommandSource) -> None:
    source.command_timeout = 0.0
    send(source, [0.4], NOW)
    assert np.array_equal(source.command(NOW + 1000 * S), [0.4])
