"""The QoS profiles of i2c_ros.ros.qos: the defaults the nodes create their entities with."""
from types import SimpleNamespace

import pytest
from rclpy.qos import HistoryPolicy, ReliabilityPolicy

from i2c_ros.ros import qos
from i2c_ros.wire import names


def test_commands_are_sent_reliable_and_taken_best_effort_newest_first():
    assert qos.COMMAND_QOS.reliability == ReliabilityPolicy.RELIABLE
    sub = qos.PLANT_COMMAND_QOS
    assert (sub.reliability, sub.history, sub.depth) == \
        (ReliabilityPolicy.BEST_EFFORT, HistoryPolicy.KEEP_LAST, 1)
    assert qos.describe(sub) == 'best effort, keep last 1'
    assert (names.COMMAND_TOPIC, qos.SUBSCRIPTION) in qos.OVERRIDABLE[names.SIMULATOR_NODE]


class _Node(SimpleNamespace):
    """The parameter calls of :func:`qos.declare_overrides`, with given overrides."""

    def __init__(self, overrides):
        super().__init__(values=dict(overrides))

    def has_parameter(self, name):
        return name in self.values

    def get_parameter(self, name):
        return SimpleNamespace(value=self.values[name])

    def declare_parameter(self, name, default, descriptor):
        self.values[name] = default
        return SimpleNamespace(value=default)


def test_overrides_still_apply_to_the_best_effort_default():
    prefix = 'qos_overrides./command.subscription.'
    node = _Node({prefix + 'reliability': 'reliable', prefix + 'depth': 10})
    got = qos.declare_overrides(node, qos.SUBSCRIPTION, '/command', qos.PLANT_COMMAND_QOS)
    assert (got.reliability, got.depth) == (ReliabilityPolicy.RELIABLE, 10)
    assert qos.PLANT_COMMAND_QOS.depth == 1  # the default is not changed
    plain = qos.declare_overrides(_Node({}), qos.SUBSCRIPTION, '/command',
                                  qos.PLANT_COMMAND_QOS)
    assert (plain.reliability, plain.depth) == (ReliabilityPolicy.BEST_EFFORT, 1)
    with pytest.raises(ValueError, match='no reliability policy'):
        qos.declare_overrides(_Node({prefix + 'reliability': 'sometimes'}), qos.SUBSCRIPTION,
                              '/command', qos.PLANT_COMMAND_QOS)
