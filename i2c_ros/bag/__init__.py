"""MCAP bags in rosbag2's layout, written and read without ROS (ROS 2 CDR messages).

Writing: :mod:`~i2c_ros.bag.writer` (serialised messages in rosbag2's MCAP layout) with
:mod:`~i2c_ros.bag.schemas` (message definitions, type hashes) and
:mod:`~i2c_ros.bag.rosbag2` (bag metadata YAML, QoS profiles). Reading:
:mod:`~i2c_ros.bag.reader` streams and decodes messages (``mcap_ros2``). What is computed
from a bag is in :mod:`i2c_ros.analysis`; replaying one over ROS in
:mod:`i2c_ros.ros.replay`.
"""
from i2c_ros.bag.reader import BagError, BagMessage, BagReader, open_bag

__all__ = ['BagError', 'BagMessage', 'BagReader', 'open_bag']
