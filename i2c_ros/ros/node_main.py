"""The start-up and shut-down that both nodes' ``main()`` share.

:func:`run` is a node process from its command line to its exit code: ``--help`` prints
the node's parameters without starting ROS (:mod:`i2c_ros.ros.parameter_help`); an
unreadable ``--params-file`` or a failed ``rclpy.init`` is one ``[FATAL]`` line and exit
code 1; numba is set up (:func:`i2c_ros.numerics.jit.setup`; the kernels the node module
imports have already called it when they were defined, so here it only states that an
entry point owns the set-up); SIGINT and SIGTERM set an event that ends the spinning
(rclpy's own handlers are off, so that the node finalises in order and exits 0).

What differs between the nodes is a *session*: a context manager that makes the
executors and the node, yields a :class:`Spin` (what to spin, until when) and releases
everything on exit. A session that cannot start raises :class:`StartError`: one
``[FATAL]`` line from the node's logger and exit code 1.
"""
from __future__ import annotations

import signal
import sys
import threading
import time
from collections.abc import Callable
from contextlib import AbstractContextManager
from dataclasses import dataclass

import rclpy
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.logging import get_logger
from rclpy.signals import SignalHandlerOptions

from i2c_ros.numerics import jit
from i2c_ros.ros.parameter_help import print_help_if_asked
from i2c_ros.ros.parameters import init_error, params_file_error

SPIN_TIMEOUT_S = 0.1
"""The longest one spin waits for work, and so how late a stop request is noticed."""


class StartError(Exception):
    """The node cannot start; :func:`run` logs the text as one FATAL line and exits 1."""


def _never() -> bool:
    return False


def _nothing() -> None:
    pass


@dataclass(frozen=True)
class Spin:
    """What :func:`run` spins: ``executor``, until ``done()``; ``between()`` after each spin."""

    executor: Executor
    done: Callable[[], bool] = _never
    between: Callable[[], None] = _nothing


Session = Callable[[threading.Event], AbstractContextManager[Spin]]
"""A node's session, given the stop event (set by SIGINT, SIGTERM or the session)."""


def fatal(node: str, text: str) -> int:
    """Print ``[FATAL] [node]: text`` on stderr (before ROS logging exists); return 1."""
    print(f'[FATAL] [{node}]: {text}', file=sys.stderr)
    return 1


def run(node: str, args: list[str] | None, session: Session, *, fatal_prefix: str = '') -> int:
    """Run the node ``node`` (module docstring) with the command line ``args``; exit code.

    ``args`` as rclpy takes them (the program name first; ``None``: ``sys.argv``).
    Spins ``executor`` of the session's :class:`Spin` until the stop event is set, rclpy
    shuts down or ``done()``, running ``between()`` after each spin. ``fatal_prefix``
    starts every FATAL line of this node.
    """
    argv = sys.argv[1:] if args is None else args[1:]
    if print_help_if_asked(node, argv):
        return 0
    reason = params_file_error(argv)
    if reason:
        return fatal(node, fatal_prefix + reason)
    jit.setup()
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except Exception as error:  # noqa: BLE001 - rclpy raises its own error types here
        return fatal(node, fatal_prefix + init_error(error))
    try:
        with session(stop) as spin:
            while not stop.is_set() and rclpy.ok() and not spin.done():
                spin.executor.spin_once(timeout_sec=SPIN_TIMEOUT_S)
                spin.between()
    except StartError as error:
        get_logger(node).fatal(fatal_prefix + str(error))
        return 1
    except ExternalShutdownException:
        pass
    finally:
        rclpy.try_shutdown()
    return 0


def drain(executor: Executor, seconds: float) -> None:
    """Spin ``executor`` for ``seconds`` more: what is already on its way gets handled."""
    until = time.monotonic() + seconds
    while rclpy.ok() and time.monotonic() < until:
        executor.spin_once(timeout_sec=0.02)


__all__ = ['SPIN_TIMEOUT_S', 'Session', 'Spin', 'StartError', 'drain', 'fatal', 'run']
