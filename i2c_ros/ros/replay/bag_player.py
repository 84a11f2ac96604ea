"""Replay a bag onto ROS 2 topics: the recorded bytes with the recorded timing.

:func:`replay_bag` republishes the recorded messages as they are (the serialised CDR bytes,
through ``Publisher.publish(bytes)``, which rclpy 7.1 sends with ``publish_raw``) with the
recorded log-time spacing divided by ``rate``. Publishers are reliable and volatile, so
every subscriber matches; before the first message it waits (at most ``wait_s``) until
every publisher has a subscriber. A topic whose message type is not installed is skipped
with a warning. Feeding the states to a fresh planner instead is
:mod:`i2c_ros.ros.replay.planner_replay`.
"""
from __future__ import annotations

import importlib
import os
import threading
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

from rclpy.duration import Duration

from i2c_ros.bag.reader import Warn, normalize_topic, open_bag
from i2c_ros.ros.qos import reliable
from i2c_ros.ros.replay.endpoint import RosEndpoint, check_rate, sleep_until


def message_class(type_name: str) -> type | None:
    """Return the Python class of ``pkg/msg/Type`` (or ``pkg/Type``), ``None`` if absent."""
    parts = type_name.split('/')
    if len(parts) == 3 and parts[1] == 'msg':
        package, name = parts[0], parts[2]
    elif len(parts) == 2:
        package, name = parts
    else:
        return None
    try:
        return getattr(importlib.import_module(f'{package}.msg'), name)
    except (ImportError, AttributeError):
        return None


@dataclass
class ReplayResult:
    """What :func:`replay_bag` published."""

    published: dict[str, int] = field(default_factory=dict)
    skipped_topics: dict[str, str] = field(default_factory=dict)
    loops: int = 0
    wall_s: float = 0.0
    interrupted: bool = False

    def to_dict(self) -> dict[str, Any]:
        """Return the result as a JSON-ready dict."""
        return {'published': dict(self.published), 'skipped_topics': dict(self.skipped_topics),
                'loops': self.loops, 'wall_s': self.wall_s, 'interrupted': self.interrupted}


def _select_topics(available: Sequence[str], topics: Iterable[str] | None) -> list[str]:
    if topics is None:
        return list(available)
    wanted = [normalize_topic(t) for t in topics]
    by_key = {normalize_topic(t): t for t in available}
    missing = [t for t in wanted if t not in by_key]
    if missing:
        raise ValueError(f'topics not in the bag: {", ".join(missing)}; the bag has '
                         f'{", ".join(sorted(available)) or "no topics"}')
    return [by_key[t] for t in dict.fromkeys(wanted)]


def replay_bag(path: str | os.PathLike[str], rate: float = 1.0, loop: bool = False,
               topics: Iterable[str] | None = None, wait_s: float = 2.0,
               domain_id: int | None = None, warn: Warn | None = None,
               stop: threading.Event | None = None) -> ReplayResult:
    """Republish the bag's messages with the recorded timing scaled by ``rate``.

    ``topics`` limits the replay (names with or without the leading slash); ``loop``
    repeats until ``stop`` is set or the process is interrupted. Topic names are used as
    recorded (relative names resolve in the root namespace).
    """
    rate = check_rate(rate)
    say = warn or (lambda _text: None)
    reader = open_bag(path, on_warning=say)
    infos = reader.topics()
    selected = _select_topics(sorted(infos), topics)
    result = ReplayResult()
    ros = RosEndpoint('i2c_bag_replay', domain_id)
    publishers: dict[str, Any] = {}
    try:
        for name in selected:
            info = infos[name]
            cls = message_class(info.schema_name)
            if info.message_encoding != 'cdr':
                result.skipped_topics[name] = f'message encoding {info.message_encoding!r}'
            elif cls is None:
                result.skipped_topics[name] = f'type {info.schema_name!r} is not installed'
            else:
                publishers[name] = ros.node.create_publisher(cls, name, reliable(100))
        for name, why in result.skipped_topics.items():
            say(f'not replaying {name}: {why}')
        if not publishers:
            raise ValueError('nothing to replay: no topic with an installed message type')
        deadline = time.monotonic() + max(0.0, wait_s)
        while time.monotonic() < deadline and any(
                p.get_subscription_count() == 0 for p in publishers.values()):
            if stop is not None and stop.is_set():
                break
            time.sleep(0.02)
        start = time.monotonic()
        try:
            while True:
                first: int | None = None
                loop_start = time.monotonic()
                for m in reader.messages(topics=list(publishers)):
                    if stop is not None and stop.is_set():
                        break
                    pub = publishers.get(m.topic)
                    if pub is None:
                        continue
                    if first is None:
                        first = m.log_time
                    sleep_until(loop_start + (m.log_time - first) / 1e9 / rate, stop)
                    pub.publish(m.data if isinstance(m.data, bytes) else bytes(m.data))
                    result.published[m.topic] = result.published.get(m.topic, 0) + 1
                result.loops += 1
                if not loop or (stop is not None and stop.is_set()) or first is None:
                    break
        except KeyboardInterrupt:
            result.interrupted = True
        result.wall_s = time.monotonic() - start
        for pub in publishers.values():
            pub.wait_for_all_acked(Duration(seconds=1.0))
    finally:
        ros.close()
    return result


__all__ = ['ReplayResult', 'message_class', 'replay_bag']
