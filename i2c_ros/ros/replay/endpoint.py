"""The replay tools' own rclpy context and node: own domain, no signal handlers, spun aside.

:class:`RosEndpoint` keeps the process's default context untouched (a replay runs inside
other programs, tests among them) and leaves SIGINT to the caller, so that an interrupted
replay can stop its children and report. With a ``domain_id`` the context joins that
private graph with localhost-only discovery (:func:`i2c_ros.ros.processes.private_ros_environ`).
"""
from __future__ import annotations

import math
import threading
import time

import rclpy
from rclpy.context import Context
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from i2c_ros.ros.processes import private_ros_environ


def check_rate(rate: float) -> float:
    """Return ``rate`` as a float; ``ValueError`` unless it is positive and finite."""
    rate = float(rate)
    if not (rate > 0 and math.isfinite(rate)):
        raise ValueError(f'--rate must be a positive number, got {rate!r}')
    return rate


def sleep_until(deadline: float, stop: threading.Event | None = None) -> None:
    """Sleep until ``time.monotonic()`` reaches ``deadline`` or ``stop`` is set."""
    while True:
        left = deadline - time.monotonic()
        if left <= 0 or (stop is not None and stop.is_set()):
            return
        time.sleep(min(left, 0.05))


class RosEndpoint:
    """An rclpy context of our own and one node on it (module docstring).

    ``domain_id`` ``None``: the environment's graph (``ROS_DOMAIN_ID`` and discovery as
    set). Otherwise the private graph ``domain_id``, localhost only.
    """

    def __init__(self, name: str, domain_id: int | None = None) -> None:
        self.context = Context()
        if domain_id is None:
            rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        else:
            with private_ros_environ(domain_id):
                rclpy.init(context=self.context, domain_id=domain_id,
                           signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(name, context=self.context,
                                      start_parameter_services=False)
        self.executor: SingleThreadedExecutor | None = None
        self._thread: threading.Thread | None = None

    def spin_in_background(self) -> None:
        """Run the node's callbacks on a daemon thread."""
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        assert self.executor is not None
        try:
            self.executor.spin()
        except (ExternalShutdownException, KeyboardInterrupt):
            pass

    def close(self) -> None:
        """Stop spinning, destroy the node and shut the context down."""
        if self.executor is not None:
            self.executor.shutdown(timeout_sec=1.0)
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        try:
            self.node.destroy_node()
        finally:
            if self.context.ok():
                self.context.try_shutdown()


__all__ = ['RosEndpoint', 'check_rate', 'sleep_until']
