"""What the simulator records about itself: its parameter record.

:func:`parameter_record` (``i2c_ros.simulator_parameters`` in the bag, for replay): every
declared parameter (JSON-encoded values) and the run's constants
(:data:`i2c_ros.wire.names.RUN_CONSTANTS`): the node's name, the task's ``dt``, the step
period, the command format, each topic's resolved name, the joints and input limits, and
the time of the record. :func:`command_status`: the level and text of its ``/diagnostics``
status in ``control_source: command``.
"""
from __future__ import annotations

import json
from typing import Any

from rclpy.node import Node

from i2c_ros.ros.node_recorder import json_value
from i2c_ros.tasks import Task
from i2c_ros.wire import names

RECORDED_TOPICS = (names.STATE_TOPIC, names.COMMAND_TOPIC, names.COVARIANCE_TOPIC,
                   names.PLAN_TOPIC, names.POLICY_TOPIC, names.APPLIED_INPUT_TOPIC)


def parameter_record(node: Node, task: Task, step_period: float, command_format: str,
                     time_ns: int) -> dict[str, str]:
    """Every parameter of ``node`` and the run's constants, JSON-encoded (module docstring)."""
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
    return record


__all__ = ['RECORDED_TOPICS', 'parameter_record']
