"""The simulator's plant-side controller in ``control_source: policy`` (docs/policy.md).

:class:`PolicySource` holds the latest message of the planner's ``policy`` topic in an
:class:`~i2c_ros.execution.executor.Executor` and gives the plant its input at every step from the
plant's own state and the stamp of that state: the policy's step for that time, the gate
where the expert controller is used, the task's input limits (method sections 2 and 4).
No policy, a stale one (past its steps or ``policy_timeout`` after its start) or a
non-finite command give zero effort, counted in ``policy_stale_steps``; an undecodable,
garbled or refused message (other dimensions, out of order, too far in the future, stale
on arrival) keeps the held policy and is counted in ``rejected_policies`` with its reason.
It also keeps what the bag analysis and the demo report of this path: the execution cost
per step measured at the plant (microseconds around the executor's call: wall time, what
the plant waits, and the thread's CPU time, which leaves out the time other work on the
machine took the core) and the policy's age at application (the state's stamp minus the
policy's start stamp).
"""
from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from typing import Any

import numpy as np
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from i2c_ros.execution.executor import NO_POLICY, OK, Executor
from i2c_ros.ros.conversions import command_to_msg
from i2c_ros.ros.node_recorder import NodeRecorder
from i2c_ros.ros.qos import OVERRIDES, POLICY_QOS, STATE_QOS
from i2c_ros.ros.serialization import serialize
from i2c_ros.tasks import Task
from i2c_ros.wire import names
from i2c_ros.wire.policy_message import PolicyMessageError, decode_msg

WINDOW = 4000
"""Samples of the step cost and the policy age kept for the percentiles (the latest)."""


class PolicySource:
    """The latest policy and the plant's input from it (module docstring).

    ``policy_timeout`` and ``future_tolerance`` (s) as :class:`~i2c_ros.execution.executor.Executor`
    takes them; set :attr:`executor`'s properties to change them at run time. One thread
    calls :meth:`receive` and :meth:`command` (the simulator's executor).
    """

    def __init__(self, task: Task, policy_timeout: float, future_tolerance: float) -> None:
        self.task = task
        self.executor = Executor(task.nx, task.nu, policy_timeout, future_tolerance)
        self.accepted = self.rejected = self.stale_steps = self.timeouts = 0
        self.steps = self.inside = 0
        self.step_us: deque[float] = deque(maxlen=WINDOW)
        self.step_cpu_us: deque[float] = deque(maxlen=WINDOW)
        self.age_ms: deque[float] = deque(maxlen=WINDOW)
        self._zero_effort = False
        self._status = NO_POLICY
        self._node: Node | None = None
        self._recorder: NodeRecorder | None = None
        self._now: Callable[[], int] = time.time_ns
        self._policy_topic = self._applied_topic = ''

    def attach(self, node: Node, recorder: NodeRecorder | None, now: Callable[[], int]) -> None:
        """Subscribe ``node`` to ``policy``.

        The subscription is raw: with a ``recorder`` each message is recorded as received,
        then decoded. ``now`` is the node's time in ns.
        """
        self._node, self._recorder, self._now = node, recorder, now
        self._policy_topic = node.resolve_topic_name(names.POLICY_TOPIC)
        self._applied_topic = node.resolve_topic_name(names.APPLIED_INPUT_TOPIC)
        on_policy: Any = self._on_policy  # rclpy passes (message, info) to two arguments
        node.create_subscription(Float64MultiArray, names.POLICY_TOPIC, on_policy, POLICY_QOS,
                                 raw=True, qos_overriding_options=OVERRIDES)

    def _on_policy(self, data: bytes, info: dict[str, Any]) -> None:
        if self._recorder is not None:
            self._recorder.record(self._policy_topic, Float64MultiArray, data, info)
        reason = self.receive(data, self._now())
        if reason is not None and self._node is not None:
            self._node.get_logger().warning(
                f'refused a policy ({self.rejected} so far): {reason}',
                throttle_duration_sec=1.0)

    def record(self, recorder: NodeRecorder, u: np.ndarray, stamp_ns: int, log_ns: int) -> None:
        """Record the input applied from the state stamped ``stamp_ns`` (``applied_input``)."""
        msg = command_to_msg(self.task, u, stamp_ns)
        recorder.add_topic(self._applied_topic, JointState, [STATE_QOS])  # on first use
        recorder.write(self._applied_topic, serialize(msg), log_ns, stamp_ns)

    def receive(self, data: bytes, now_ns: int) -> str | None:
        """Decode a serialised ``policy`` message and hold it: ``None``, or why it was refused."""
        try:
            policy = decode_msg(deserialize_message(data, Float64MultiArray))
        except PolicyMessageError as err:
            reason: str | None = str(err)
        except Exception as err:  # noqa: BLE001 - any undecodable bytes are a bad policy
            reason = f'undecodable policy ({type(err).__name__}: {err})'
        else:
            reason = self.executor.update(policy, now_ns)
        if reason is None:
            self.accepted += 1
        else:
            self.rejected += 1
        return reason

    def command(self, x: np.ndarray, stamp_ns: int) -> tuple[np.ndarray, str]:
        """The input (a new array) for the plant state ``x`` stamped ``stamp_ns``; the status.

        Zero effort unless the executor's status is ``ok``; clipped to the plant's input
        limits as well as the policy's (they differ when the planner's task does).
        """
        start, cpu = time.perf_counter_ns(), time.thread_time_ns()
        cmd = self.executor.command(x, stamp_ns)
        self.step_cpu_us.append((time.thread_time_ns() - cpu) * 1e-3)
        self.step_us.append((time.perf_counter_ns() - start) * 1e-3)
        self.steps += 1
        self._status = cmd.status
        if cmd.status != OK:
            self.stale_steps += 1
            if not self._zero_effort and self.accepted:
                self.timeouts += 1
                if self._node is not None:
                    self._node.get_logger().info(f'policy {cmd.status}: input set to zero')
            self._zero_effort = True
            return np.zeros(self.task.nu), cmd.status
        self._zero_effort = False
        self.inside += cmd.inside
        policy = self.executor.policy
        if policy is not None:
            self.age_ms.append((stamp_ns - policy.origin_ns) * 1e-6)
        return self.task.clip(cmd.u), cmd.status  # the plant's limits, as for commands

    def status(self) -> tuple[str, str]:
        """The level and text of the simulator's status while it executes policies."""
        if self._status == OK:
            return 'OK', 'executing the policy'
        if self._status == NO_POLICY:
            return 'OK', 'no policy yet: zero input'
        return 'WARN', f'policy {self._status.replace("_", "-")}: zero input'

    def counters(self) -> dict[str, float | int]:
        """The counters and percentiles for the simulator's status and summary."""
        step50, step99 = _percentiles(self.step_us)
        cpu50, _ = _percentiles(self.step_cpu_us)
        age50, age99 = _percentiles(self.age_ms)
        executed = self.steps - self.stale_steps
        return {
            'accepted_policies': self.accepted,
            names.REJECTED_POLICIES: self.rejected,
            names.POLICY_STALE_STEPS: self.stale_steps,
            'policy_timeouts': self.timeouts,
            names.POLICY_GATE_INSIDE: self.inside / executed if executed else float('nan'),
            names.POLICY_STEP_US: step50,
            names.POLICY_STEP_US_P99: step99,
            names.POLICY_STEP_CPU_US: cpu50,
            names.POLICY_AGE_MS_P50: age50,
            names.POLICY_AGE_MS_P99: age99,
        }


def _percentiles(samples: deque[float]) -> tuple[float, float]:
    values = list(samples)
    if not values:
        return float('nan'), float('nan')
    p50, p99 = np.percentile(values, (50, 99))
    return float(p50), float(p99)


__all__ = ['PolicySource', 'WINDOW']
