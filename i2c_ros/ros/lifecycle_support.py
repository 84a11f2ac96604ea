"""Two work-arounds of rclpy 7.1 (Jazzy) for a lifecycle node spun by several threads.

:class:`Deferred` hands entity destruction to the thread that spins an executor;
:func:`refuse_invalid_transitions` makes ``~/change_state`` answer a transition the
current state lacks with ``success: false`` instead of raising inside the service.
"""
from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

RCLError = _rclpy.RCLError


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


__all__ = ['Deferred', 'refuse_invalid_transitions']
