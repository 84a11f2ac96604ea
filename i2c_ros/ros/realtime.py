"""Real-time scheduling of one thread (ROS-free): ``SCHED_FIFO`` where the OS allows it.

The planner's state-to-command thread asks for ``SCHED_FIFO`` at a priority, as
ros2_control's ``controller_manager`` does for its update loop: a state that arrives then
preempts every normally scheduled thread of the machine (the solver, the simulator, other
work) as soon as its wait returns. Linux grants it to a process with ``CAP_SYS_NICE`` or
an ``RLIMIT_RTPRIO`` (``ulimit -r``, ``/etc/security/limits.conf``: ``@realtime - rtprio
99``) at least the priority; elsewhere the request is refused and the thread keeps normal
scheduling. The kernel's real-time throttling (``/proc/sys/kernel/sched_rt_runtime_us``)
still leaves the other threads 5 % of each second, and the thread blocks in its wait set
between states, so it cannot starve the machine.
"""
from __future__ import annotations

import os
import threading

MAX_PRIORITY = 99
"""The highest ``SCHED_FIFO`` priority on Linux."""


def request_fifo(priority: int, tid: int | None = None) -> str | None:
    """Ask for ``SCHED_FIFO`` at ``priority`` (1-99) for thread ``tid`` (default: the caller).

    Returns ``None`` when granted, else one line saying why not (the thread then keeps its
    scheduling). ``priority`` 0 asks for nothing and returns ``None``. Raises
    ``ValueError`` for a priority outside 0-99.
    """
    if not 0 <= int(priority) <= MAX_PRIORITY:
        raise ValueError(f'real-time priority must be in [0, {MAX_PRIORITY}], got {priority}')
    if priority == 0:
        return None
    if not hasattr(os, 'sched_setscheduler'):
        return 'this OS has no sched_setscheduler'
    native = threading.get_native_id() if tid is None else int(tid)
    try:
        os.sched_setscheduler(native, os.SCHED_FIFO, os.sched_param(int(priority)))
    except OSError as err:
        hint = (' (needs CAP_SYS_NICE or an rtprio limit >= the priority, e.g. ulimit -r)'
                if err.errno == 1 else '')
        return f'{err.strerror or err}{hint}'
    return None


def scheduling(tid: int | None = None) -> tuple[str, int]:
    """The scheduling policy and priority of thread ``tid`` (default: the caller).

    The policy by name: ``SCHED_FIFO``, ``SCHED_OTHER``, ...
    """
    native = threading.get_native_id() if tid is None else int(tid)
    policy = os.sched_getscheduler(native)
    label = {getattr(os, n): n for n in ('SCHED_OTHER', 'SCHED_FIFO', 'SCHED_RR', 'SCHED_BATCH',
                                         'SCHED_IDLE') if hasattr(os, n)}.get(policy, str(policy))
    return label, int(os.sched_getparam(native).sched_priority)


__all__ = ['MAX_PRIORITY', 'request_fifo', 'scheduling']
