"""Work-arounds of rclpy 7.1 (Jazzy) for a lifecycle node spun by several threads.

:class:`Deferred` hands entity destruction to the thread that spins an executor;
:func:`refuse_invalid_transitions` makes ``~/change_state`` answer a transition the
current state lacks with ``success: false`` instead of raising inside the service.
:func:`deliver_responses` (used by both nodes, for every service they offer: lifecycle
and parameters) sends a service response again when rmw_fastrtps dropped it because the
caller's response reader was not matched yet, so that no call is left unanswered.
"""
from __future__ import annotations

import re
import threading
import time
import warnings
from collections.abc import Callable, Iterable
from typing import Any

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

RCLError = _rclpy.RCLError
UNDELIVERED = 'failed to send response (timeout)'
"""The start of rclpy's warning for a response the middleware dropped."""
RESPONSE_PATIENCE_S = 30.0
"""How long a service keeps sending one response while its caller's reader is unmatched."""


class Deferred:
    """Work for the thread that spins an executor, run between two of its spins.

    rclpy 7.1 cannot destroy an entity while another thread builds a wait set holding it
    (``InvalidHandle``); a lifecycle transition runs in a worker thread of the planning
    executor, so cleanup hands the destruction to the spinning threads.
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._work: list[Callable[[], object]] = []

    def add(self, work: Callable[[], object]) -> None:
        """Queue ``work``."""
        with self._lock:
            self._work.append(work)

    def run(self) -> None:
        """Run the queued work, oldest first."""
        with self._lock:
            work, self._work = self._work, []
        for item in work:
            item()


def refuse_invalid_transitions(change_state: Callable[[Any, Any], Any], logger: Any,
                                request: Any, response: Any) -> Any:
    """``~/change_state``, answering ``success: false`` to a transition the state lacks.

    rclpy 7.1 raises inside the service there, and the caller never hears back.
    """
    try:
        return change_state(request, response)
    except RCLError as error:
        logger.warning(f'transition {request.transition.id} {request.transition.label!r} '
                       f'refused: {error}')
        response.success = False
        return response


class _Sending(threading.local):
    """Per thread: whether a response is being sent here, and whether it was dropped."""

    active = False
    dropped = False


_SENDING = _Sending()
_HOOK_LOCK = threading.Lock()


def _install_drop_hook() -> None:
    """Route rclpy's dropped-response warning to the sending thread (once per process).

    rclpy reports the middleware's timeout only as a ``RuntimeWarning``; the filter shows
    every one of them (not once per line), and the hook marks it on the thread that sent
    the response instead of printing it. Other warnings, and this one from a send outside
    :func:`deliver_responses`, are shown as before.
    """
    with _HOOK_LOCK:
        if getattr(warnings.showwarning, 'i2c_ros_drop_hook', False):
            return
        shown = warnings.showwarning

        def show(message: Warning | str, category: type[Warning], filename: str,
                 lineno: int, file: Any = None, line: str | None = None) -> None:
            if _SENDING.active and issubclass(category, RuntimeWarning) \
                    and str(message).startswith(UNDELIVERED):
                _SENDING.dropped = True
                return
            shown(message, category, filename, lineno, file, line)

        show.i2c_ros_drop_hook = True  # type: ignore[attr-defined]
        warnings.showwarning = show
        warnings.filterwarnings('always', message=re.escape(UNDELIVERED),
                                category=RuntimeWarning)


def deliver_responses(services: Iterable[Any], logger: Any,
                      patience_s: float = RESPONSE_PATIENCE_S) -> None:
    """Make each of ``services`` send a response again while the middleware drops it.

    A client sees a service as ready once its own request writer and response reader
    match the server's; the server matches the client's reader on its own discovery,
    which under load can come later. rmw_fastrtps then waits for that match for the
    response writer's ``max_blocking_time`` only and drops the response, and the caller
    (nav2's lifecycle manager, ``ros2 lifecycle get``) waits for it for good. Here a
    dropped response is sent again, each attempt waiting that long in the middleware,
    until it goes out or ``patience_s`` have passed (then one warning); a caller gone
    in between ends the attempts at once (the middleware sends nothing to it).
    """
    _install_drop_hook()
    for service in services:
        service.send_response = _send_until_delivered(service.send_response,
                                                      service.srv_name, logger, patience_s)


def _send_until_delivered(send: Callable[[Any, Any], None], name: str, logger: Any,
                          patience_s: float) -> Callable[[Any, Any], None]:
    def send_until_delivered(response: Any, header: Any) -> None:
        deadline = time.monotonic() + patience_s
        attempts = 0
        while True:
            attempts += 1
            _SENDING.active, _SENDING.dropped = True, False
            try:
                send(response, header)
            finally:
                _SENDING.active = False
            if not _SENDING.dropped:
                if attempts > 1:
                    logger.info(f'{name}: response delivered at attempt {attempts} (the '
                                "caller's response reader matched late)")
                return
            if time.monotonic() >= deadline:
                logger.warning(f'{name}: response dropped {attempts} times over '
                               f"{patience_s:g} s: the caller's response reader never "
                               'matched')
                return
            time.sleep(0.01)
    return send_until_delivered


__all__ = ['RESPONSE_PATIENCE_S', 'UNDELIVERED', 'Deferred', 'deliver_responses',
           'refuse_invalid_transitions']
