"""Helpers of the ROS-interface tests: node processes, a listener, upright checks."""
from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState

from i2c_ros import tasks

REPO = Path(__file__).resolve().parents[2]
PENDULUM_CONFIG = REPO / 'config' / 'pendulum.yaml'
PENDULUM = tasks.pendulum()


def ros_args(params: tuple[str, ...] = (), ns: str | None = None,
             remaps: tuple[str, ...] = (), params_file: Path | None = None) -> list[str]:
    """``--ros-args`` with ``-p`` for each of ``params``, ``-r`` for each remap."""
    args = ['--ros-args']
    if params_file is not None:
        args += ['--params-file', str(params_file)]
    if ns:
        args += ['-r', f'__ns:={ns}']
    for r in remaps:
        args += ['-r', r]
    for p in params:
        args += ['-p', p]
    return args


def start_planner(processes, *params: str, name: str = 'planner', ns: str | None = None,
                  remaps: tuple[str, ...] = (), params_file: Path | None = None):
    """``python -m i2c_ros.ros.planner_node`` with the arguments of :func:`ros_args`."""
    return processes.start([sys.executable, '-m', 'i2c_ros.ros.planner_node',
                            *ros_args(params, ns, remaps, params_file)], name)


def start_simulator(processes, *params: str, name: str = 'simulator', ns: str | None = None,
                    remaps: tuple[str, ...] = (), params_file: Path | None = None):
    """``python -m i2c_ros.ros.simulator_node`` with the arguments of :func:`ros_args`."""
    return processes.start([sys.executable, '-m', 'i2c_ros.ros.simulator_node',
                            *ros_args(params, ns, remaps, params_file)], name)


def start_executor(processes, *params: str, name: str = 'executor', ns: str | None = None,
                   remaps: tuple[str, ...] = (), params_file: Path | None = None):
    """``python -m i2c_ros.ros.executor_node`` with the arguments of :func:`ros_args`."""
    return processes.start([sys.executable, '-m', 'i2c_ros.ros.executor_node',
                            *ros_args(params, ns, remaps, params_file)], name)


def wait_log(ros, processes, proc, text: str, timeout: float = 120.0) -> None:
    """Spin until ``text`` is in the log of ``proc`` (fail with the log if it exits)."""
    ok = ros.spin_until(lambda: text in processes.log(proc) or proc.poll() is not None,
                        timeout)
    assert ok and proc.poll() is None, processes.log(proc)[-3000:]


def wrap(angle: float) -> float:
    """``angle`` in ``[-pi, pi)``."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


def upright_at_end(states: list[JointState], seconds: float = 1.0, tol: float = 0.3) -> bool:
    """Whether every pendulum state of the last ``seconds`` (by stamp) is within ``tol``."""
    if not states:
        return False
    stamps = np.array([s.header.stamp.sec + 1e-9 * s.header.stamp.nanosec for s in states])
    last = [s for s, t in zip(states, stamps, strict=True) if t >= stamps[-1] - seconds]
    i = list(states[-1].name).index('pendulum')
    return len(last) > 5 and all(abs(wrap(s.position[i])) < tol for s in last)


class Lifecycle:
    """Clients of a lifecycle node's ``change_state`` and ``get_state`` services.

    Each call waits for its answer once, for ``CALL_TIMEOUT_S``; configure for
    ``CONFIGURE_TIMEOUT_S``: the planner compiles its kernels and solves cold there, tens of
    seconds on a cold numba cache and more on a loaded machine (the harness's
    ``READY_TIMEOUT_S`` for a planner to become ready).
    """

    CALL_TIMEOUT_S = 60.0
    CONFIGURE_TIMEOUT_S = 300.0
    PROBE_S = 2.0

    def __init__(self, ros, node: str) -> None:
        self.ros = ros
        self.change = ros.node.create_client(ChangeState, f'{node}/change_state')
        self.get = ros.node.create_client(GetState, f'{node}/get_state')

    def wait(self, timeout: float = 60.0) -> bool:
        """Wait until the node hears this client: both services matched, a ``get_state`` answered.

        ``service_is_ready`` tells only that this client's endpoints matched the node's; the
        node matches this client's endpoints on its own discovery, and a request sent
        before that can go unanswered (the first call after a start-up on a loaded
        machine). An answer shows that both sides matched, for ``change_state`` too (a
        node learns another participant's endpoints in the order they were made, this
        client's ``change_state`` ones first). ``get_state`` changes nothing, so it is
        sent again every ``PROBE_S`` until one is answered; no check runs before that.
        """
        end = time.monotonic() + timeout
        if not self.ros.spin_until(lambda: self.change.service_is_ready()
                                   and self.get.service_is_ready(), timeout):
            return False
        while time.monotonic() < end:
            future = self.get.call_async(GetState.Request())
            if self.ros.spin_until(future.done, min(self.PROBE_S, end - time.monotonic())):
                return True
        return False

    def _call(self, client, request, timeout: float = CALL_TIMEOUT_S):
        future = client.call_async(request)
        assert self.ros.spin_until(future.done, timeout), \
            f'lifecycle service {client.srv_name} unanswered for {timeout:g} s'
        return future.result()

    def state(self) -> str:
        """The current state's label."""
        return self._call(self.get, GetState.Request()).current_state.label

    def transition(self, transition_id: int) -> bool:
        """Request a transition (``lifecycle_msgs/Transition`` id); whether it succeeded."""
        request = ChangeState.Request(transition=Transition(id=transition_id))
        timeout = self.CONFIGURE_TIMEOUT_S if transition_id == Transition.TRANSITION_CONFIGURE \
            else self.CALL_TIMEOUT_S
        return self._call(self.change, request, timeout).success


class PendulumDriver:
    """The test's noiseless pendulum, stepped on the latest command it receives."""

    def __init__(self, ros, qos: QoSProfile | int = 10, state_topic: str = 'state',
                 command_topic: str = 'command') -> None:
        self.ros = ros
        self.commands: list[JointState] = []
        ros.node.create_subscription(JointState, command_topic, self._on_command, 50)
        self.pub = ros.node.create_publisher(JointState, state_topic, qos)
        self.received_at: list[float] = []

    def _on_command(self, msg: JointState) -> None:
        self.commands.append(msg)
        self.received_at.append(time.monotonic())

    def message(self, x: np.ndarray, stamp_ns: int) -> JointState:
        """The pendulum state ``x`` as a ``JointState`` stamped ``stamp_ns``."""
        from i2c_ros.ros.conversions import state_to_msg

        return state_to_msg(PENDULUM, x, stamp_ns)

    def drive(self, seconds: float, x: np.ndarray | None = None, edit=None) -> np.ndarray:
        """Step and publish for ``seconds``; ``edit(msg)`` may rename or add joints."""
        x = PENDULUM.x0.copy() if x is None else x
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            u = np.array(self.commands[-1].effort[:1]) if self.commands else np.zeros(1)
            x = PENDULUM.dynamics(x[None], u[None])[0]
            msg = self.message(x, time.time_ns())
            if edit is not None:
                edit(msg)
            self.pub.publish(msg)
            self.ros.spin_for(PENDULUM.dt)
        return x
