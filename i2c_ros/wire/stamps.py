"""Which message stamps a node trusts: the stamp-trust rule (docs/nodes.md, "Stamp trust").

A stamp is judged against the receiving node's own clock at the moment the message is
handled (``now``, ROS time: sim time under ``use_sim_time``), never against another
message's stamp alone:

* ``0`` is *unset*. A state must be stamped; a command may be unstamped (a
  ``Float64MultiArray`` has no header, a ``JointTrajectory`` stamped 0 means "now").
* A stamp later than ``now + future_tolerance`` is from another clock (or a clock that
  went back): refused.
* A stamp earlier than ``now - max_age`` is stale: refused.
* A node clock that reads 0 (sim time before the first ``/clock``) cannot judge: refused.

A refused message changes nothing in the node: not the last stamp, not the time of the
last good message (so not the timeouts), not the held input. What the node keeps of a
trusted message's stamp is bounded by the rule: the planner's "newer than the previous
state" check (:class:`StampOrder`) can make later good states look old for at most
``future_tolerance``, and :func:`future_tolerance` is at most half of ``state_timeout``,
so no single message takes control away for longer than ``state_timeout``. A previous
stamp that is now more than ``future_tolerance`` ahead of the clock (the clock was reset:
a restarted ``/clock``) is forgotten rather than held against new states. Timeouts always
run from the node's receive time, never from a message's stamp; so the simulator inherits
nothing from a command's stamp.

No ROS imports here.
"""
from __future__ import annotations

FUTURE_TOLERANCE_S = 0.1
"""The most a stamp may be ahead of the receiver's clock (clock skew between hosts)."""


def future_tolerance(timeout_s: float) -> float:
    """The future tolerance in seconds: :data:`FUTURE_TOLERANCE_S`, at most ``timeout_s / 2``.

    ``timeout_s <= 0`` (no timeout) gives :data:`FUTURE_TOLERANCE_S`.
    """
    if timeout_s <= 0:
        return FUTURE_TOLERANCE_S
    return min(FUTURE_TOLERANCE_S, 0.5 * timeout_s)


def untrusted(stamp_ns: int, now_ns: int, max_age_s: float, future_s: float,
              allow_unset: bool = False) -> str | None:
    """Why a message stamped ``stamp_ns`` received at ``now_ns`` is not trusted, or ``None``.

    ``max_age_s <= 0`` disables the age check; ``allow_unset`` accepts the stamp 0 (then
    judged as received now).
    """
    if stamp_ns == 0:
        return None if allow_unset else 'unset stamp (0)'
    if now_ns <= 0:
        return 'this node clock is not set yet (no /clock under use_sim_time)'
    ahead = (stamp_ns - now_ns) * 1e-9
    if ahead > future_s:
        return f'stamped {ahead:.3f} s ahead of this node clock (another clock?)'
    age = -ahead
    if max_age_s > 0 and age > max_age_s:
        return f'stamped {age:.3f} s ago (older than {max_age_s:g} s)'
    return None


class StampOrder:
    """The last adopted stamp of a stream: each new one must be later (module docstring)."""

    def __init__(self) -> None:
        self.last_ns = -1

    def refuse(self, stamp_ns: int, now_ns: int, future_s: float) -> str | None:
        """Why ``stamp_ns`` is out of order, or ``None``; forgets a last stamp now ahead."""
        if self.last_ns > now_ns + future_s * 1e9:
            self.last_ns = -1
        if stamp_ns <= self.last_ns:
            return 'stamped before the previous one'
        return None

    def adopt(self, stamp_ns: int) -> None:
        """Remember ``stamp_ns`` as the last one (after every check passed)."""
        self.last_ns = stamp_ns


__all__ = ['FUTURE_TOLERANCE_S', 'StampOrder', 'future_tolerance', 'untrusted']
