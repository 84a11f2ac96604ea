"""The simulator's held command in ``control_source: command`` (method section 7).

``command`` (in ``command_format``: ``JointState`` effort on the actuated joints, a
``Float64MultiArray`` or a ``JointTrajectory``) is held until the next one;
``command_timeout`` seconds after the last valid command the input drops to zero. Commands
are saturated to the input limits (counted in ``saturated_commands``); bad ones
(undecodable, wrong size, unknown or locked joints, non-finite, or a stamp the rule of
:mod:`i2c_ros.wire.stamps` does not trust: older than ``command_timeout`` or ahead of the node
clock; 0 is "unstamped" and taken) are counted in ``rejected_commands`` (those for their
stamp also in ``untrusted_command_stamps``), logged with a throttled warning and otherwise
ignored: they neither replace the held input nor renew the timeout, which runs from the
receive time, never from a command's stamp.

:class:`CommandSource` is the counterpart of :class:`~i2c_ros.ros.policy_source.PolicySource`
(``control_source: policy``): the simulator asks either for the input of a step.
"""
from __future__ import annotations

import threading
from typing import Any

import numpy as np
from rclpy.impl.rcutils_logger import RcutilsLogger
from rclpy.serialization import deserialize_message

from i2c_ros.tasks import Task
from i2c_ros.wire import names
from i2c_ros.wire.decode import MessageError, command_from_msg, stamp_to_ns
from i2c_ros.wire.stamps import future_tolerance, untrusted


class CommandSource:
    """The latest valid command and the input it gives the plant (module docstring).

    ``command_type`` is the message class of ``command_format``; :attr:`command_timeout`
    (s, 0: never) may be changed at run time. :meth:`receive` runs on the subscription's
    callback, :meth:`command` on the step timer, :meth:`counters` from any thread.
    """

    def __init__(self, task: Task, command_type: type, command_timeout: float,
                 logger: RcutilsLogger) -> None:
        self.task = task
        self.command_type = command_type
        self.command_timeout = command_timeout
        self._logger = logger
        self._lock = threading.Lock()
        self._zero = np.zeros(task.nu)
        self._held = self._zero
        self._last_ns: int | None = None
        self._timed_out = False
        self.accepted = self.rejected = self.untrusted = 0
        self.saturated = self.timeouts = 0

    def receive(self, data: bytes, now_ns: int) -> None:
        """Decode a serialised command received at ``now_ns``; hold it, or refuse it."""
        try:
            msg = deserialize_message(data, self.command_type)
            u = command_from_msg(self.task, msg)
        except MessageError as err:
            self._reject(str(err))
            return
        except Exception as err:  # noqa: BLE001 - any undecodable bytes are a bad command
            self._reject(f'undecodable command ({type(err).__name__}: {err})')
            return
        header = getattr(msg, 'header', None)
        timeout = self.command_timeout
        reason = None if header is None else untrusted(
            stamp_to_ns(header.stamp), now_ns, timeout, future_tolerance(timeout), True)
        if reason:
            with self._lock:
                self.untrusted += 1
            self._reject(f'command {reason}')
            return
        clipped = self.task.clip(u)
        with self._lock:
            if not np.array_equal(clipped, u):
                self.saturated += 1
            self._held = clipped
            self._last_ns = now_ns
            self._timed_out = False
            self.accepted += 1

    def _reject(self, reason: str) -> None:
        with self._lock:
            self.rejected += 1
            count = self.rejected
        self._logger.warning(f'rejected command ({count} so far): {reason}',
                             throttle_duration_sec=1.0)

    def command(self, now_ns: int) -> np.ndarray:
        """The held command, or zero before the first and after the timeout."""
        with self._lock:
            if self._last_ns is None:
                return self._zero
            timeout = self.command_timeout
            if timeout > 0 and now_ns - self._last_ns > timeout * 1e9:
                newly = not self._timed_out
                if newly:
                    self._timed_out = True
                    self.timeouts += 1
            else:
                return self._held
        if newly:
            self._logger.info(f'no command for {timeout:g} s: input set to zero')
        return self._zero

    def counters(self, now_ns: int) -> dict[str, Any]:
        """The command counters for the simulator's status and summary."""
        with self._lock:
            age = None if self._last_ns is None else (now_ns - self._last_ns) / 1e9
            return {
                names.ACCEPTED_COMMANDS: self.accepted,
                names.REJECTED_COMMANDS: self.rejected,
                'untrusted_command_stamps': self.untrusted,
                'saturated_commands': self.saturated,
                'command_timeouts': self.timeouts,
                'command_age': -1.0 if age is None else age,
                'timed_out': self._timed_out or self._last_ns is None,
            }

    def status(self, now_ns: int) -> tuple[str, str]:
        """The level and text of the simulator's status while it holds commands."""
        values = self.counters(now_ns)
        if values['command_age'] < 0:
            level, text = 'OK', 'no command yet: zero input'
        elif values['timed_out']:
            level, text = 'WARN', (f'command timed out after {self.command_timeout:g} s: '
                                   'zero input')
        else:
            level, text = 'OK', 'holding command'
        if values[names.REJECTED_COMMANDS]:
            text += f'; {values[names.REJECTED_COMMANDS]} commands rejected'
        return level, text


__all__ = ['CommandSource']
