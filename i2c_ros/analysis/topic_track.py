"""Every topic of a bag: its message count, type and rate, and the bag's log-time span.

The first part of the analysis summary (:mod:`i2c_ros.analysis.analyze`): ``duration_s``
(last minus first log time of any message), the log times themselves, the message count
and per topic (as recorded, with its slashes) the count, the mean rate and the type.
"""
from __future__ import annotations

from typing import Any

from i2c_ros.analysis.stats import TopicStats
from i2c_ros.analysis.track import Track
from i2c_ros.bag.reader import BagMessage


class TopicTrack(Track):
    """Counts and log-time span of every topic (module docstring)."""

    def __init__(self) -> None:
        self.topics: dict[str, TopicStats] = {}
        self.first_ns: int | None = None
        self.last_ns: int | None = None

    def on_message(self, m: BagMessage, role: str) -> None:
        """Count one message of any topic."""
        stats = self.topics.get(m.topic)
        if stats is None:
            stats = self.topics[m.topic] = TopicStats(m.topic, m.schema_name)
        stats.add(m.log_time)
        if self.first_ns is None:
            self.first_ns = m.log_time
        self.last_ns = m.log_time if self.last_ns is None else max(self.last_ns, m.log_time)

    def summary(self) -> dict[str, Any]:
        """The summary's span and topic keys."""
        duration = None
        if self.first_ns is not None and self.last_ns is not None:
            duration = (self.last_ns - self.first_ns) / 1e9
        return {
            'duration_s': duration,
            'start_time_ns': self.first_ns,
            'end_time_ns': self.last_ns,
            'message_count': sum(t.count for t in self.topics.values()),
            'topics': {name: {'count': t.count, 'rate_hz': t.rate_hz, 'type': t.schema_name}
                       for name, t in sorted(self.topics.items())},
        }


__all__ = ['TopicTrack']
