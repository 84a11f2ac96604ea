"""What the simulator records about itself and about the robot: its parameter record, markers.

:func:`parameter_record` (``i2c_ros.simulator_parameters`` in the bag, for replay): every
declared parameter (JSON-encoded values) and the run's constants
(:data:`i2c_ros.wire.names.RUN_CONSTANTS`): the node's name, the task's ``dt``, the step
period, the command format, each topic's resolved name, the joints and input limits, the
time of the record and the plant's engine (``plant``: engine, version, timestep, substeps,
integrator, model hash).

:class:`RobotMarkers` (URDF tasks): ``robot_markers``, the robot's links and joints at the
plant's state (:func:`i2c_ros.ros.markers.arm_markers`, in the URDF's root frame), at most
``robot_markers_rate`` times per second of plant time; published only while someone
subscribes (no cost otherwise) and recorded in the bag, so that a viewer shows the arm
moving from the bag as well as live.
"""
from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

import numpy as np
from rclpy.node import Node
from rclpy.serialization import serialize_message
from visualization_msgs.msg import MarkerArray

from i2c_ros.ros.markers import arm_markers
from i2c_ros.ros.node_recorder import NodeRecorder, json_value
from i2c_ros.ros.qos import MARKERS_QOS
from i2c_ros.ros.serialization import cdr_length
from i2c_ros.tasks import Task
from i2c_ros.tasks.robots.kinematics import Arm
from i2c_ros.wire import names

RECORDED_TOPICS = (names.STATE_TOPIC, names.COMMAND_TOPIC, names.COVARIANCE_TOPIC,
                   names.PLAN_TOPIC, names.POLICY_TOPIC, names.APPLIED_INPUT_TOPIC,
                   names.GOAL_POSE_TOPIC, names.GOAL_JOINTS_TOPIC, names.ROBOT_MARKERS_TOPIC)


def parameter_record(node: Node, task: Task, step_period: float, command_format: str,
                     time_ns: int, plant: Mapping[str, object] | None = None) -> dict[str, str]:
    """Every parameter of ``node`` and the run's constants, JSON-encoded (module docstring).

    ``plant``: the plant's :meth:`~i2c_ros.engines.plant.Plant.info`, under ``plant``.
    """
    declared: dict[str, Any] = node.get_parameters_by_prefix('')  # Parameter objects
    record = {name: json.dumps(json_value(p.value)) for name, p in sorted(declared.items())}
    record.update({
        'node': json.dumps(node.get_fully_qualified_name()),
        names.TASK_DT: json.dumps(task.dt),
        names.STEP_PERIOD: json.dumps(step_period),
        'command_format': json.dumps(command_format),
        names.TOPIC_NAMES: json.dumps({t: node.resolve_topic_name(t) for t in RECORDED_TOPICS}),
        'joint_names': json.dumps(list(task.joint_names)),
        'actuated_joints': json.dumps(list(task.actuated_joints)),
        'u_min': json.dumps(task.u_min.tolist()),
        'u_max': json.dumps(task.u_max.tolist()),
        'time_ns': json.dumps(time_ns),
    })
    if plant is not None:
        record[names.PLANT] = json.dumps(dict(plant))
    return record


def has_robot(task: Task) -> bool:
    """Whether ``task`` has a robot model to draw (a URDF task)."""
    return isinstance(task.arm, Arm)


class RobotMarkers:
    """``robot_markers`` of a URDF task's plant (module docstring).

    Made only for a task with a robot model (:func:`has_robot`); ``rate`` in markers per
    second of plant time (0: none), changeable through :attr:`rate`.
    """

    def __init__(self, node: Node, task: Task, rate: float,
                 recorder: NodeRecorder | None) -> None:
        self._task = task
        self._recorder = recorder
        self._publisher = node.create_publisher(MarkerArray, names.ROBOT_MARKERS_TOPIC,
                                                MARKERS_QOS)
        self.topic = self._publisher.topic_name
        if recorder is not None:
            recorder.add_topic(self.topic, MarkerArray, [MARKERS_QOS])
        self.rate = rate
        self._last_step: int | None = None
        self._lengths: dict[tuple[int, ...], int | None] = {}
        self.sent = 0

    def _serialize(self, msg: MarkerArray) -> bytes:
        """CDR bytes of ``msg``, cut to the exact length (:func:`~.serialization.serialize`).

        The length depends only on the markers' point counts (the names and frame are the
        same every time), so it is computed once per shape: the walk costs four times the
        serialisation itself.
        """
        data = serialize_message(msg)
        shape = tuple(len(m.points) for m in msg.markers)
        if shape not in self._lengths:
            self._lengths[shape] = cdr_length(msg)
        length = self._lengths[shape]
        return data[:length] if length is not None and length <= len(data) else data

    def step(self, x: np.ndarray, steps: int, now_ns: int) -> None:
        """After the plant's step number ``steps`` to ``x``: markers when due and wanted."""
        if self.rate <= 0:
            return
        every = max(1, round(1.0 / (self.rate * self._task.dt)))
        if self._last_step is not None and steps - self._last_step < every:
            return
        watched = self._publisher.get_subscription_count() > 0
        recording = self._recorder is not None and not self._recorder.closed
        if not (watched or recording):
            return
        self._last_step = steps
        msg = arm_markers(self._task, x, now_ns)
        if not msg.markers:
            return
        data = self._serialize(msg)  # once, for the subscribers and the bag
        if watched:
            self._publisher.publish(data)
            self.sent += 1
        if recording:
            assert self._recorder is not None
            self._recorder.write(self.topic, data, now_ns, now_ns)


__all__ = ['RECORDED_TOPICS', 'RobotMarkers', 'has_robot', 'parameter_record']
