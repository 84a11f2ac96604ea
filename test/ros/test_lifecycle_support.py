"""deliver_responses: a response the middleware dropped is sent again (no ROS graph).

rclpy reports a dropped response only as a ``RuntimeWarning`` from the send; the stand-in
services here warn the same way (through the C API, as rclpy does).
"""
from __future__ import annotations

import ctypes
import threading
import warnings

from i2c_ros.ros.lifecycle_support import UNDELIVERED, deliver_responses

DROPPED = f'{UNDELIVERED}: client will not receive response, at rmw_response.cpp:153'


def _warn_from_c(text: str) -> None:
    ctypes.pythonapi.PyErr_WarnEx(ctypes.py_object(RuntimeWarning), text.encode(), 1)


class Logger:
    def __init__(self) -> None:
        self.lines: list[tuple[str, str]] = []

    def info(self, text: str) -> None:
        self.lines.append(('info', text))

    def warning(self, text: str) -> None:
        self.lines.append(('warning', text))


class Service:
    """Drops the first ``drops`` responses (with rclpy's warning), then delivers."""

    srv_name = '/planner_node/get_state'

    def __init__(self, drops: int) -> None:
        self.drops = drops
        self.attempts = 0
        self.delivered: list[object] = []

    def send_response(self, response: object, header: object) -> None:
        self.attempts += 1
        if self.attempts <= self.drops:
            _warn_from_c(DROPPED)
        else:
            self.delivered.append(response)


def test_a_dropped_response_is_sent_again_until_it_goes_out():
    service, log = Service(drops=3), Logger()
    deliver_responses([service], log)
    service.send_response('state', 'header')
    assert service.attempts == 4 and service.delivered == ['state']
    assert log.lines == [('info', '/planner_node/get_state: response delivered at attempt 4 '
                                  "(the caller's response reader matched late)")]


def test_a_delivered_response_is_sent_once_and_quietly():
    service, log = Service(drops=0), Logger()
    deliver_responses([service], log)
    service.send_response('state', 'header')
    assert service.attempts == 1 and service.delivered == ['state'] and log.lines == []


def test_the_attempts_end_after_the_patience_with_one_warning():
    service, log = Service(drops=10**9), Logger()
    deliver_responses([service], log, patience_s=0.2)
    service.send_response('state', 'header')
    assert 2 <= service.attempts < 100 and not service.delivered
    assert len(log.lines) == 1 and log.lines[0][0] == 'warning'
    assert 'never matched' in log.lines[0][1]


def test_other_warnings_and_drops_outside_a_delivery_are_still_shown():
    service, log = Service(drops=1), Logger()
    deliver_responses([service], log)
    with warnings.catch_warnings(record=True) as shown:
        warnings.simplefilter('always')
        deliver_responses([], log)  # the hook again, inside this recording
        _warn_from_c(DROPPED)
        service.send_response('state', 'header')
        warnings.warn('unrelated', UserWarning, stacklevel=1)
    texts = [str(w.message) for w in shown]
    assert texts == [DROPPED, 'unrelated'] and service.delivered == ['state']


def test_a_drop_on_another_thread_meanwhile_is_shown_and_not_resent():
    class Busy(Service):
        def send_response(self, response: object, header: object) -> None:
            other = threading.Thread(target=_warn_from_c, args=(DROPPED,))
            other.start()
            other.join()
            super().send_response(response, header)

    service, log = Busy(drops=0), Logger()
    with warnings.catch_warnings(record=True) as shown:
        warnings.simplefilter('always')
        deliver_responses([service], log)
        service.send_response('state', 'header')
    assert service.attempts == 1 and log.lines == []
    assert [str(w.message) for w in shown] == [DROPPED]
