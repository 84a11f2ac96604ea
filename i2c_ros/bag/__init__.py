"""Bag tools: write, read, analyse, plot, report and replay recorded i2c runs (MCAP, ROS 2 CDR).

Writing: :mod:`~i2c_ros.bag.writer` (serialised messages in rosbag2's MCAP layout) with
:mod:`~i2c_ros.bag.schemas` (message definitions, type hashes) and
:mod:`~i2c_ros.bag.rosbag2` (bag metadata YAML, QoS profiles). Reading:
:mod:`~i2c_ros.bag.reader` streams and decodes messages (``mcap_ros2``). Analysis:
:mod:`~i2c_ros.analysis.analyze` computes the closed-loop numbers in one pass from
:mod:`~i2c_ros.analysis.stats`, :mod:`~i2c_ros.analysis.recorded` and
:mod:`~i2c_ros.analysis.diagnostics` into an :mod:`~i2c_ros.analysis.result`;
:mod:`~i2c_ros.analysis.plots` and :mod:`~i2c_ros.analysis.report` draw it. None of these imports
ROS. Replay needs rclpy: :mod:`~i2c_ros.ros.replay.bag_player` republishes a bag,
:mod:`~i2c_ros.ros.replay.planner_replay` feeds its states to a fresh planner, both through
:mod:`~i2c_ros.ros.replay.endpoint`. The names both the nodes and these tools use are in
:mod:`i2c_ros.wire.names`.
"""
from i2c_ros.bag.reader import BagError, BagMessage, BagReader, open_bag

__all__ = ['BagError', 'BagMessage', 'BagReader', 'open_bag']
