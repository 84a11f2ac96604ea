"""Which messages of a topic a recorder keeps: one in ``every``, the first one included.

A bag that a user keeps for hours holds every state and command but only a sample of the
large per-replan messages (plans, policies): whole-horizon trajectories at the replan rate
are most of a bag's bytes, and each one is nearly the one before shifted by a replan
period. Keeping one in ``every`` is systematic, so the kept ones are evenly spread over
the run and a recorded run starts with its first plan (which the start analysis reads).
The planner's ``/diagnostics`` carry the per-replan counters of all of them.
"""
from __future__ import annotations

from collections.abc import Iterable


class Decimation:
    """Per topic, keep one message in ``every`` (1: all; topics not set: all)."""

    def __init__(self) -> None:
        self._every: dict[str, int] = {}
        self.received: dict[str, int] = {}
        """Messages offered, by decimated topic."""

    def set(self, topics: Iterable[str], every: int) -> None:
        """Keep one in ``every`` of each of ``topics``; raises ``ValueError`` below 1."""
        if int(every) < 1:
            raise ValueError(f'keep one message in every {every}: it must be >= 1')
        for topic in topics:
            self._every[topic] = int(every)
            self.received.setdefault(topic, 0)

    def every(self, topic: str) -> int:
        """One kept in how many messages of ``topic``."""
        return self._every.get(topic, 1)

    def keep(self, topic: str) -> bool:
        """Whether the next message of ``topic`` is kept (counts it as received)."""
        every = self._every.get(topic)
        if every is None:
            return True
        n = self.received[topic]
        self.received[topic] = n + 1
        return n % every == 0


__all__ = ['Decimation']
