"""A stand-in planner for the replay tests: answers each state with the recording's controller.

Usage: ``python fake_planner.py PARAMS_JSON [--ros-args ...]``. It declares the parameters
the synthetic bag records, writes the values it received to ``PARAMS_JSON``, then answers
every ``state`` with ``command`` (effort = the conftest controller, stamp copied from the
state) and a ``/diagnostics`` status named ``i2c_planner``.
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.executors import ExternalShutdownException
from sensor_msgs.msg import JointState

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bagdata import PARAMETERS, controller  # noqa: E402


def main() -> int:
    out = Path(sys.argv[1])
    rclpy.init(args=sys.argv)
    node = rclpy.create_node('fake_planner')
    for name in PARAMETERS:
        node.declare_parameter(name, None, ParameterDescriptor(dynamic_typing=True))
    values = {name: str(node.get_parameter(name).value) for name in PARAMETERS}
    out.write_text(json.dumps(values))
    pub = node.create_publisher(JointState, 'command', 10)
    diag = node.create_publisher(DiagnosticArray, '/diagnostics', 10)

    def on_state(msg: JointState) -> None:
        t0 = time.perf_counter()
        x = np.array([msg.position[0], msg.velocity[0]])
        cmd = JointState()
        cmd.header.stamp = msg.header.stamp
        cmd.name = ['pendulum']
        cmd.effort = [controller(x)]
        pub.publish(cmd)
        status = DiagnosticStatus(name='i2c_planner', message='ok')
        status.values = [KeyValue(key='solve_ms', value=repr((time.perf_counter() - t0) * 1e3))]
        arr = DiagnosticArray()
        arr.status = [status]
        diag.publish(arr)

    node.create_subscription(JointState, 'state', on_state, 10)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
