"""ROS 2 glue: the planner and simulator nodes, parameters, messages, QoS and recording.

:mod:`~i2c_ros.ros.conversions` builds messages (read back by :mod:`i2c_ros.wire.decode`),
:mod:`~i2c_ros.ros.serialization` serialises them for the bag writer of
:mod:`i2c_ros.bag.writer`, :mod:`~i2c_ros.ros.node_recorder` records a node's topics;
:mod:`~i2c_ros.ros.replay` plays bags back over ROS. The only sub-package of
:mod:`i2c_ros` besides :mod:`i2c_ros.commands.replay` that imports rclpy.
"""
