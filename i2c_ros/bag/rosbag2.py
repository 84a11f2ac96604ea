"""rosbag2's metadata layout: the bag metadata YAML and the offered QoS profiles.

rosbag2's MCAP storage keeps, besides the messages, a metadata record ``rosbag2`` with key
``serialized_metadata``: the bag's ``BagMetadata`` (version 9) as YAML, without the
``rosbag2_bagfile_information`` key. Each channel has the metadata
``offered_qos_profiles``: a YAML sequence of the publishers' QoS profiles with enum names
such as ``reliable``. :func:`yaml_dump` writes both, laid out like yaml-cpp's ``Dump``
(what ``ros2 bag`` writes), so ``ros2 bag info``, ``rosbags`` and Foxglove read them.
No ROS imports: a profile is an rclpy ``QoSProfile`` or a mapping in the same layout.
"""
from __future__ import annotations

import json
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

METADATA_RECORD = 'rosbag2'
"""Name of the MCAP metadata record that holds the bag metadata."""

METADATA_VERSION = 9
INFINITE_NS = 2 ** 63 - 1

# rmw_qos_*_policy_to_str names, by the rmw enum values (rmw/types.h, Jazzy).
_HISTORY = {0: 'system_default', 1: 'keep_last', 2: 'keep_all', 3: 'unknown'}
_RELIABILITY = {0: 'system_default', 1: 'reliable', 2: 'best_effort', 3: 'unknown',
                4: 'best_available'}
_DURABILITY = {0: 'system_default', 1: 'transient_local', 2: 'volatile', 3: 'unknown',
               4: 'best_available'}
_LIVELINESS = {0: 'system_default', 1: 'automatic', 2: 'manual_by_node', 3: 'manual_by_topic',
               4: 'unknown', 5: 'best_available'}

# --------------------------------------------------------------------------- YAML

_PLAIN = re.compile(r'^[A-Za-z_/][A-Za-z0-9_./\-]*$')
_YAML_WORDS = frozenset({'true', 'false', 'yes', 'no', 'on', 'off', 'null', 'y', 'n'})


def _scalar(value: object) -> str:
    if value is None:
        return '~'
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    text = str(value)
    if _PLAIN.match(text) and text.lower() not in _YAML_WORDS:
        return text
    return json.dumps(text)


def _yaml_lines(value: object, indent: int) -> list[str]:
    pad = ' ' * indent
    if isinstance(value, Mapping):
        if not value:
            return [pad + '{}']
        lines = []
        for key, item in value.items():
            if isinstance(item, (Mapping, list, tuple)) and item:
                lines.append(f'{pad}{_scalar(key)}:')
                lines.extend(_yaml_lines(item, indent + 2))
            else:
                lines.append(f'{pad}{_scalar(key)}: {_inline(item)}')
        return lines
    if isinstance(value, (list, tuple)):
        if not value:
            return [pad + '[]']
        lines = []
        for item in value:
            if isinstance(item, (Mapping, list, tuple)) and item:
                inner = _yaml_lines(item, indent + 2)
                lines.append(f'{pad}- {inner[0][indent + 2:]}')
                lines.extend(inner[1:])
            else:
                lines.append(f'{pad}- {_inline(item)}')
        return lines
    return [pad + _scalar(value)]


def _inline(value: object) -> str:
    if isinstance(value, Mapping):
        return '{}'
    if isinstance(value, (list, tuple)):
        return '[]'
    return _scalar(value)


def yaml_dump(value: object) -> str:
    """Block-style YAML of nested dicts, lists and scalars, laid out like yaml-cpp's Dump."""
    return '\n'.join(_yaml_lines(value, 0))


def _duration(value: Any) -> dict[str, int]:
    """Return an rmw time ``{sec, nsec}`` from a ``Duration``, nanoseconds or a mapping."""
    if isinstance(value, Mapping):
        return {'sec': int(value['sec']), 'nsec': int(value['nsec'])}
    ns = getattr(value, 'nanoseconds', value)
    ns = INFINITE_NS if ns is None else int(ns)
    if ns < 0 or ns >= INFINITE_NS:
        ns = INFINITE_NS
    return {'sec': ns // 1_000_000_000, 'nsec': ns % 1_000_000_000}


def _policy(table: Mapping[int, str], value: Any) -> str:
    if isinstance(value, str):
        return value
    return table.get(int(value), 'unknown')


def qos_profile_dict(profile: object) -> dict[str, object]:
    """One offered QoS profile in rosbag2's metadata version 9 layout.

    ``profile`` is an rclpy ``QoSProfile`` (for example ``TopicEndpointInfo.qos_profile``)
    or a mapping in the same layout (returned normalised).
    """
    def get(key: str, default: Any) -> Any:
        if isinstance(profile, Mapping):
            return profile.get(key, default)
        return getattr(profile, key, default)

    return {
        'history': _policy(_HISTORY, get('history', 3)),
        'depth': int(get('depth', 0)),
        'reliability': _policy(_RELIABILITY, get('reliability', 3)),
        'durability': _policy(_DURABILITY, get('durability', 3)),
        'deadline': _duration(get('deadline', INFINITE_NS)),
        'lifespan': _duration(get('lifespan', INFINITE_NS)),
        'liveliness': _policy(_LIVELINESS, get('liveliness', 4)),
        'liveliness_lease_duration': _duration(get('liveliness_lease_duration', INFINITE_NS)),
        'avoid_ros_namespace_conventions': bool(get('avoid_ros_namespace_conventions', False)),
    }


def qos_profiles_yaml(profiles: Iterable[object]) -> str:
    """Return the ``offered_qos_profiles`` channel metadata: a YAML sequence of profiles."""
    return yaml_dump([qos_profile_dict(p) for p in profiles])


# --------------------------------------------------------------------------- bag metadata


@dataclass
class TopicMetadata:
    """One recorded topic as the bag metadata lists it."""

    name: str
    type_name: str
    offered_qos: list[dict[str, object]] = field(default_factory=list)
    type_hash: str = ''
    message_count: int = 0


def bag_metadata(file_name: str, topics: Iterable[TopicMetadata], first_log_ns: int | None,
                 last_log_ns: int, ros_distro: str) -> dict[str, object]:
    """rosbag2 ``BagMetadata`` (version 9) of a one-file bag, as rosbag2's YAML encoder lays it out.

    ``first_log_ns`` is ``None`` for a bag without messages (start and duration 0).
    """
    topics = list(topics)
    start = first_log_ns or 0
    duration = last_log_ns - start if first_log_ns is not None else 0
    total = sum(t.message_count for t in topics)
    listed = [{
        'topic_metadata': {
            'name': t.name,
            'type': t.type_name,
            'serialization_format': 'cdr',
            'offered_qos_profiles': t.offered_qos,
            'type_description_hash': t.type_hash,
        },
        'message_count': t.message_count,
    } for t in topics]
    return {
        'version': METADATA_VERSION,
        'storage_identifier': 'mcap',
        'duration': {'nanoseconds': duration},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': total,
        'topics_with_message_count': listed,
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [file_name],
        'files': [{
            'path': file_name,
            'starting_time': {'nanoseconds_since_epoch': start},
            'duration': {'nanoseconds': duration},
            'message_count': total,
        }],
        'custom_data': None,
        'ros_distro': ros_distro,
    }


__all__ = ['INFINITE_NS', 'METADATA_RECORD', 'METADATA_VERSION', 'TopicMetadata',
           'bag_metadata', 'qos_profile_dict', 'qos_profiles_yaml', 'yaml_dump']
