"""An MCAP recorder of serialised ROS 2 messages, in the layout rosbag2's MCAP plugin writes.

The file is what ``ros2 bag record -s mcap`` (ROS 2 Jazzy) would write, so that
``ros2 bag info/play``, Foxglove, the ``mcap`` library and ``rosbags`` read it:

* header profile ``ros2``; every channel has message encoding ``cdr`` and a schema with
  encoding ``ros2msg`` holding the complete message definition: the ``.msg`` text of the
  type followed by the text of every type it depends on, each after a line of 80 ``=`` and
  a line ``MSG: pkg/Type`` (rosbag2's ``LocalMessageDefinitionSource``; the ``ros2msg``
  encoding of rosbag2's ``docs/message_definition_encoding.md``);
* channel metadata ``offered_qos_profiles`` (the YAML sequence that rosbag2 metadata
  version 9 writes, with enum names such as ``reliable``) and ``topic_type_hash``
  (``RIHS01_...``);
* a ``rosbag2`` metadata record with key ``serialized_metadata`` (the bag metadata YAML,
  without the ``rosbag2_bagfile_information`` key) written on :meth:`McapRecorder.close`.

Messages are written as given (already CDR serialised, for example by a raw subscription),
so recording costs no deserialisation. ``log_time`` is the receive time and
``publish_time`` the ``header.stamp`` of messages that start with a ``std_msgs/Header``
(else the publisher's source time, else the receive time).

Crash safety: chunks are compressed (zstd) and the chunk in progress is written out at
least every ``flush_interval`` seconds, so a recorder killed with ``SIGKILL`` loses at most
that much; the file is then a valid MCAP prefix without summary, which a streaming reader
(``mcap.reader.NonSeekingReader``) reads up to the cut. :meth:`McapRecorder.close` writes
the summary, statistics and indexes. Every public method is thread safe.

Message definitions and type hashes come from the installed interface packages
(``share/<pkg>/msg/<Type>.msg`` and ``.json``), found on ``AMENT_PREFIX_PATH``, under the
Python prefix (ROS 2 wheels in a virtualenv) or next to the package's Python module.
This module imports ``rclpy`` only in :func:`serialize`.
"""
from __future__ import annotations

import importlib.util
import json
import os
import re
import struct
import sys
import threading
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

from mcap.writer import CompressionType, Writer

__all__ = ['DELIMITER', 'DefinitionNotFoundError', 'McapRecorder', 'cdr_length',
           'header_stamp_ns', 'message_definition', 'qos_profile_dict', 'qos_profiles_yaml',
           'ros_type_name', 'serialize', 'type_hash', 'yaml_dump']

DELIMITER = '=' * 80 + '\n'
LIBRARY = 'i2c_ros.recorder/0.1.0'
ROSBAG2_METADATA_VERSION = 9
INFINITE_NS = 2 ** 63 - 1

_MSG_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
_PRIMITIVES = frozenset({'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8',
                         'int16', 'uint16', 'int32', 'uint32', 'int64', 'uint64', 'string',
                         'wstring'})
_ROS_NAME = r'[a-zA-Z][a-zA-Z0-9_]*'
_TYPE_NAME = re.compile(rf'^({_ROS_NAME})/(?:({_ROS_NAME})/)?({_ROS_NAME})$')
_HEADER_FIELD = re.compile(r'^\s*std_msgs/(?:msg/)?Header\s+\w+', re.MULTILINE)

# rmw_qos_*_policy_to_str names, by the rmw enum values (rmw/types.h, Jazzy).
_HISTORY = {0: 'system_default', 1: 'keep_last', 2: 'keep_all', 3: 'unknown'}
_RELIABILITY = {0: 'system_default', 1: 'reliable', 2: 'best_effort', 3: 'unknown',
                4: 'best_available'}
_DURABILITY = {0: 'system_default', 1: 'transient_local', 2: 'volatile', 3: 'unknown',
               4: 'best_available'}
_LIVELINESS = {0: 'system_default', 1: 'automatic', 2: 'manual_by_node', 3: 'manual_by_topic',
               4: 'unknown', 5: 'best_available'}


class DefinitionNotFoundError(LookupError):
    """No installed ``.msg`` file for a message type."""


# --------------------------------------------------------------------------- definitions


def _prefixes(package: str) -> list[Path]:
    """Install prefixes that may hold ``share/<package>``, most specific first."""
    found: list[Path] = []
    for entry in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if entry:
            found.append(Path(entry))
    spec = importlib.util.find_spec(package) if package.isidentifier() else None
    if spec is not None and spec.origin:
        # <prefix>/lib/pythonX.Y/site-packages/<package>/__init__.py
        parents = Path(spec.origin).resolve().parents
        if len(parents) > 4:
            found.append(parents[4])
    found.append(Path(sys.prefix))
    return found


def _split_type(name: str) -> tuple[str, str, str]:
    """``pkg/msg/Type`` or ``pkg/Type`` as (package, namespace, type)."""
    match = _TYPE_NAME.match(name)
    if not match:
        raise ValueError(f'not a ROS interface type name: {name!r}')
    package, namespace, type_ = match.groups()
    return package, namespace or 'msg', type_


@lru_cache(maxsize=256)
def _interface_file(name: str, extension: str) -> Path:
    package, namespace, type_ = _split_type(name)
    for prefix in _prefixes(package):
        candidate = prefix / 'share' / package / namespace / f'{type_}{extension}'
        if candidate.is_file():
            return candidate
    raise DefinitionNotFoundError(f'no {namespace}/{type_}{extension} of package {package!r} '
                                  f'found (AMENT_PREFIX_PATH, {sys.prefix})')


@lru_cache(maxsize=256)
def _msg_spec(name: str) -> tuple[str, tuple[str, ...]]:
    """Return the ``.msg`` text of a type and its dependencies as rosbag2 parses them."""
    package = _split_type(name)[0]
    text = _interface_file(name, '.msg').read_text(encoding='utf-8')
    deps = set()
    for match in _MSG_FIELD_TYPE.finditer(text):
        field_type = match.group(1)
        if field_type in _PRIMITIVES:
            continue
        deps.add(field_type if '/' in field_type else f'{package}/{field_type}')
    return text, tuple(sorted(deps))


@lru_cache(maxsize=128)
def message_definition(name: str) -> str:
    r"""Return the complete ``ros2msg`` definition of ``name`` (e.g. ``std_msgs/msg/String``).

    Same text as rosbag2's ``LocalMessageDefinitionSource::get_full_text``: the type's
    ``.msg`` file, then each dependency (depth first, in sorted order, each once) after
    ``\n`` + 80 ``=`` + ``\nMSG: <dependency as written>\n``.
    """
    seen: set[str] = set()

    def append(type_name: str, depth: int) -> str:
        if depth <= 0:
            raise RecursionError(f'message definition of {name} nests too deeply')
        text, deps = _msg_spec(type_name)
        parts = [text]
        for dep in deps:
            if dep not in seen:
                seen.add(dep)
                parts.append(f'\n{DELIMITER}MSG: {dep}\n')
                parts.append(append(dep, depth - 1))
        return ''.join(parts)

    return append(name, 50)


@lru_cache(maxsize=128)
def type_hash(name: str) -> str:
    """Return the ``RIHS01_...`` type description hash of ``name`` from its ``.json``.

    Returns ``''`` when the interface package ships no type description (pre-Iron ROS).
    """
    package, namespace, type_ = _split_type(name)
    full = f'{package}/{namespace}/{type_}'
    try:
        path = _interface_file(full, '.json')
    except DefinitionNotFoundError:
        return ''
    hashes = json.loads(path.read_text(encoding='utf-8')).get('type_hashes', [])
    for entry in hashes:
        if entry.get('type_name') == full:
            return str(entry.get('hash_string', ''))
    return ''


def ros_type_name(msg_type: Any) -> str:
    """Return ``pkg/msg/Type`` of a message class, an instance or a ``pkg/[msg/]Type`` name."""
    if isinstance(msg_type, str):
        return '/'.join(_split_type(msg_type))
    cls = msg_type if isinstance(msg_type, type) else type(msg_type)
    module = cls.__module__.split('.')
    if len(module) < 2:
        raise ValueError(f'{cls!r} is not a generated ROS 2 interface class')
    return f'{module[0]}/{module[1]}/{cls.__name__}'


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


def _duration(value: object) -> dict[str, int]:
    """Return an rmw time ``{sec, nsec}`` from a ``Duration``, nanoseconds or a mapping."""
    if isinstance(value, Mapping):
        return {'sec': int(value['sec']), 'nsec': int(value['nsec'])}
    ns = getattr(value, 'nanoseconds', value)
    ns = INFINITE_NS if ns is None else int(ns)
    if ns < 0 or ns >= INFINITE_NS:
        ns = INFINITE_NS
    return {'sec': ns // 1_000_000_000, 'nsec': ns % 1_000_000_000}


def _policy(table: Mapping[int, str], value: object) -> str:
    if isinstance(value, str):
        return value
    return table.get(int(value), 'unknown')  # type: ignore[call-overload]


def qos_profile_dict(profile: object) -> dict[str, object]:
    """One offered QoS profile in rosbag2's metadata version 9 layout.

    ``profile`` is an rclpy ``QoSProfile`` (for example ``TopicEndpointInfo.qos_profile``)
    or a mapping in the same layout (returned normalised).
    """
    get = profile.get if isinstance(profile, Mapping) else (
        lambda key, default=None: getattr(profile, key, default))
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


# --------------------------------------------------------------------------- serialisation

_BASIC_SIZES = {'boolean': 1, 'octet': 1, 'char': 1, 'int8': 1, 'uint8': 1, 'wchar': 2,
                'int16': 2, 'uint16': 2, 'int32': 4, 'uint32': 4, 'float': 4, 'int64': 8,
                'uint64': 8, 'double': 8}


class _UnsupportedFieldError(TypeError):
    """A field type whose CDR size :func:`cdr_length` does not compute."""


def _align(pos: int, size: int) -> int:
    size = min(size, 8)
    return (pos + size - 1) // size * size


def _items_end(value_type: Any, values: Any, pos: int) -> int:
    count = len(values)
    if count == 0:
        return pos
    if type(value_type).__name__ == 'BasicType':
        size = _BASIC_SIZES.get(value_type.typename)
        if size is None:
            raise _UnsupportedFieldError(value_type.typename)
        return _align(pos, size) + count * size
    for item in values:
        pos = _field_end(value_type, item, pos)
    return pos


def _field_end(slot: Any, value: Any, pos: int) -> int:
    kind = type(slot).__name__
    if kind == 'BasicType':
        size = _BASIC_SIZES.get(slot.typename)
        if size is None:
            raise _UnsupportedFieldError(slot.typename)
        return _align(pos, size) + size
    if kind in ('UnboundedString', 'BoundedString'):
        return _align(pos, 4) + 4 + len(value.encode('utf-8')) + 1
    if kind == 'NamespacedType':
        return _struct_end(value, pos)
    if kind == 'Array':
        return _items_end(slot.value_type, value, pos)
    if kind in ('UnboundedSequence', 'BoundedSequence'):
        return _items_end(slot.value_type, value, _align(pos, 4) + 4)
    raise _UnsupportedFieldError(kind)


def _struct_end(msg: Any, pos: int) -> int:
    for name, slot in zip(msg.get_fields_and_field_types(), msg.SLOT_TYPES, strict=True):
        pos = _field_end(slot, getattr(msg, name), pos)
    return pos


def cdr_length(msg: Any) -> int | None:
    """Return the exact XCDR1 length (with the 4-byte encapsulation) of a message.

    Walks the generated class's ``SLOT_TYPES`` with plain CDR alignment (each primitive
    aligned to its size, at most 8, from the start of the payload). Returns ``None`` for
    field types it does not handle (wide strings, ``long double``).
    """
    try:
        return 4 + _struct_end(msg, 0)
    except _UnsupportedFieldError:
        return None


def serialize(msg: Any) -> bytes:
    """Serialise a message with ``rclpy.serialization.serialize_message`` (real CDR).

    ``rmw_serialize`` of Fast DDS sizes the buffer by its estimate, which can leave a few
    undefined bytes after the message (4 for a ``JointState``); readers that check the
    length (``rosbags``) reject those, so the result is cut to :func:`cdr_length`.
    """
    from rclpy.serialization import serialize_message

    data = serialize_message(msg)
    length = cdr_length(msg)
    return data[:length] if length is not None and length <= len(data) else data


# --------------------------------------------------------------------------- recorder


def header_stamp_ns(data: bytes | bytearray | memoryview) -> int:
    """``header.stamp`` (ns) of a CDR message whose first field is a ``std_msgs/Header``.

    Returns 0 if ``data`` is too short. The encapsulation's second byte gives the byte
    order (odd: little endian); the stamp follows the 4-byte encapsulation header.
    """
    if len(data) < 12:
        return 0
    order = '<' if data[1] & 1 else '>'
    sec, nanosec = struct.unpack_from(order + 'iI', data, 4)
    return sec * 1_000_000_000 + nanosec


@dataclass
class _Topic:
    channel_id: int
    type_name: str
    offered_qos: list[dict[str, object]]
    type_hash: str
    has_header: bool
    count: int = 0


class McapRecorder:
    """Write serialised ROS 2 messages to an MCAP file readable by rosbag2 and Foxglove.

    ``path`` is the ``.mcap`` file (its directory is created). ``compression`` is
    ``'zstd'``, ``'lz4'`` or ``''``. A chunk is closed when it exceeds ``chunk_size`` bytes
    or when ``flush_interval`` seconds have passed since the last flush (checked on every
    write and by :meth:`flush_if_due`), and written to the operating system at once.
    """

    def __init__(self, path: str | os.PathLike[str], *, compression: str = 'zstd',
                 chunk_size: int = 256 * 1024, flush_interval: float = 0.5,
                 ros_distro: str | None = None, library: str = LIBRARY) -> None:
        kinds = {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4,
                 '': CompressionType.NONE, 'none': CompressionType.NONE}
        if compression not in kinds:
            raise ValueError(f'compression must be one of zstd, lz4 or none, not {compression!r}')
        if flush_interval <= 0 or chunk_size <= 0:
            raise ValueError('flush_interval and chunk_size must be positive')
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.compression = '' if compression == 'none' else compression
        self.ros_distro = ros_distro or os.environ.get('ROS_DISTRO') or 'jazzy'
        self._flush_interval = float(flush_interval)
        self._lock = threading.Lock()
        self._file = open(self.path, 'wb')  # noqa: SIM115 - closed in close()
        self._writer = Writer(self._file, chunk_size=chunk_size, compression=kinds[compression])
        self._writer.start(profile='ros2', library=library)
        self._writer.flush()
        self._topics: dict[str, _Topic] = {}
        self._schemas: dict[str, int] = {}
        self._first_log_ns: int | None = None
        self._last_log_ns = 0
        self._last_flush = time.monotonic()
        self._closed = False

    # ---- topics

    def add_topic(self, topic: str, msg_type: Any, offered_qos: Sequence[object] = (),
                  topic_type_hash: str | None = None) -> int:
        """Register ``topic`` (idempotent) and return its channel id.

        ``msg_type`` is a message class or a ``pkg/msg/Type`` name; ``offered_qos`` the
        publishers' QoS profiles (rclpy ``QoSProfile`` or mappings); ``topic_type_hash``
        defaults to the installed type description hash.
        """
        type_name = ros_type_name(msg_type)
        with self._lock:
            self._check_open()
            known = self._topics.get(topic)
            if known is not None:
                if known.type_name != type_name:
                    raise ValueError(f'topic {topic} is recorded as {known.type_name}, '
                                     f'not {type_name}')
                return known.channel_id
            definition = message_definition(type_name)
            schema_id = self._schemas.get(type_name)
            if schema_id is None:
                schema_id = self._writer.register_schema(type_name, 'ros2msg',
                                                         definition.encode('utf-8'))
                self._schemas[type_name] = schema_id
            digest = type_hash(type_name) if topic_type_hash is None else topic_type_hash
            profiles = [qos_profile_dict(p) for p in offered_qos]
            channel_id = self._writer.register_channel(
                topic, 'cdr', schema_id,
                {'offered_qos_profiles': yaml_dump(profiles), 'topic_type_hash': digest})
            has_header = bool(_HEADER_FIELD.match(_first_field(definition)))
            self._topics[topic] = _Topic(channel_id, type_name, profiles, digest, has_header)
            return channel_id

    def has_topic(self, topic: str) -> bool:
        """Whether ``topic`` has been registered."""
        with self._lock:
            return topic in self._topics

    # ---- messages

    def write(self, topic: str, data: bytes, log_time_ns: int,
              publish_time_ns: int | None = None, sequence: int = 0) -> None:
        """Append one serialised (CDR) message on a registered topic.

        ``publish_time_ns`` defaults to the message's ``header.stamp`` when its type starts
        with a header and the stamp is non-zero, else to ``log_time_ns``. Passing a value
        uses the header stamp all the same when there is one; the value is the fallback.
        """
        with self._lock:
            self._check_open()
            entry = self._topics.get(topic)
            if entry is None:
                raise KeyError(f'topic {topic!r} is not registered; call add_topic first')
            publish = 0
            if entry.has_header:
                publish = header_stamp_ns(data)
            if publish <= 0:
                publish = log_time_ns if publish_time_ns is None else publish_time_ns
            self._writer.add_message(entry.channel_id, int(log_time_ns), bytes(data),
                                     int(publish), int(sequence) & 0xFFFFFFFF)
            entry.count += 1
            if self._first_log_ns is None or log_time_ns < self._first_log_ns:
                self._first_log_ns = int(log_time_ns)
            self._last_log_ns = max(self._last_log_ns, int(log_time_ns))
            self._flush_if_due_locked()

    def write_message(self, topic: str, msg: Any, log_time_ns: int,
                      publish_time_ns: int | None = None, sequence: int = 0) -> None:
        """Serialise ``msg`` with :func:`serialize` and :meth:`write` it.

        Registers the topic (without offered QoS) on first use.
        """
        if not self.has_topic(topic):
            self.add_topic(topic, type(msg))
        self.write(topic, serialize(msg), log_time_ns, publish_time_ns, sequence)

    def add_metadata(self, name: str, data: Mapping[str, object]) -> None:
        """Write a metadata record (values become strings) and flush it to disk."""
        with self._lock:
            self._check_open()
            self._writer.add_metadata(name, {str(k): str(v) for k, v in data.items()})
            self._writer.flush()
            self._last_flush = time.monotonic()

    # ---- flushing and closing

    def flush(self) -> None:
        """Close the chunk in progress and hand everything written so far to the OS."""
        with self._lock:
            if not self._closed:
                self._writer.flush()
                self._last_flush = time.monotonic()

    def flush_if_due(self) -> None:
        """:meth:`flush` if ``flush_interval`` has passed since the last flush."""
        with self._lock:
            if not self._closed:
                self._flush_if_due_locked()

    def message_counts(self) -> dict[str, int]:
        """Messages written so far, by topic."""
        with self._lock:
            return {name: t.count for name, t in self._topics.items()}

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` has run."""
        return self._closed

    def close(self) -> None:
        """Write the ``rosbag2`` metadata record, the summary and the indexes; close the file.

        Idempotent.
        """
        with self._lock:
            if self._closed:
                return
            self._closed = True
            try:
                self._writer.add_metadata('rosbag2', {
                    'serialized_metadata': yaml_dump(self._bag_metadata()),
                    'ROS_DISTRO': self.ros_distro,
                })
                self._writer.finish()
                self._file.flush()
                os.fsync(self._file.fileno())
            finally:
                self._file.close()

    def __enter__(self) -> McapRecorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ---- internals

    def _check_open(self) -> None:
        if self._closed:
            raise ValueError(f'recorder of {self.path} is closed')

    def _flush_if_due_locked(self) -> None:
        now = time.monotonic()
        if now - self._last_flush >= self._flush_interval:
            self._writer.flush()
            self._last_flush = now

    def _bag_metadata(self) -> dict[str, object]:
        """rosbag2 ``BagMetadata`` (version 9) as rosbag2's YAML encoder lays it out."""
        start = self._first_log_ns or 0
        duration = self._last_log_ns - start if self._first_log_ns is not None else 0
        total = sum(t.count for t in self._topics.values())
        topics = [{
            'topic_metadata': {
                'name': name,
                'type': t.type_name,
                'serialization_format': 'cdr',
                'offered_qos_profiles': t.offered_qos,
                'type_description_hash': t.type_hash,
            },
            'message_count': t.count,
        } for name, t in self._topics.items()]
        return {
            'version': ROSBAG2_METADATA_VERSION,
            'storage_identifier': 'mcap',
            'duration': {'nanoseconds': duration},
            'starting_time': {'nanoseconds_since_epoch': start},
            'message_count': total,
            'topics_with_message_count': topics,
            'compression_format': '',
            'compression_mode': '',
            'relative_file_paths': [self.path.name],
            'files': [{
                'path': self.path.name,
                'starting_time': {'nanoseconds_since_epoch': start},
                'duration': {'nanoseconds': duration},
                'message_count': total,
            }],
            'custom_data': None,
            'ros_distro': self.ros_distro,
        }


def _first_field(definition: str) -> str:
    """Return the first line of a ``.msg`` text that is neither blank nor a comment."""
    for line in definition.splitlines():
        stripped = line.split('#', 1)[0].strip()
        if stripped:
            return stripped
    return ''
