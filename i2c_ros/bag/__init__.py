"""Bag tools: read, analyse, plot, report and replay recorded i2c runs (MCAP, ROS 2 CDR).

:mod:`~i2c_ros.bag.reader` streams messages (no ROS needed), :mod:`~i2c_ros.bag.analyze`
computes the closed-loop numbers in one pass, :mod:`~i2c_ros.bag.plots` and
:mod:`~i2c_ros.bag.report` draw them, :mod:`~i2c_ros.bag.replay` republishes a bag with
rclpy (imported only there).
"""
from i2c_ros.bag.reader import BagError, BagMessage, BagReader, open_bag

__all__ = ['BagError', 'BagMessage', 'BagReader', 'open_bag']
