"""An MCAP writer of serialised ROS 2 messages, in the layout rosbag2's MCAP plugin writes.

The file is what ``ros2 bag record -s mcap`` (ROS 2 Jazzy) would write, so that
``ros2 bag info/play``, Foxglove, the ``mcap`` library, ``rosbags`` and
:mod:`i2c_ros.bag.reader` read it:

* header profile ``ros2``; every channel has message encoding ``cdr`` and a schema with
  encoding ``ros2msg`` holding the complete message definition (:mod:`~i2c_ros.bag.schemas`);
* channel metadata ``offered_qos_profiles`` and ``topic_type_hash`` (``RIHS01_...``);
* a ``rosbag2`` metadata record with key ``serialized_metadata`` (the bag metadata YAML of
  :mod:`~i2c_ros.bag.rosbag2`) written on :meth:`McapRecorder.close`.

Messages are written as given (already CDR serialised, by a raw subscription or
:func:`i2c_ros.ros.serialization.serialize`), so recording costs no deserialisation and
this module needs no ROS. ``log_time`` is the receive time and ``publish_time`` the
``header.stamp`` of messages that start with a ``std_msgs/Header`` (else the publisher's
source time, else the receive time).

Crash safety: chunks are compressed (zstd) and the chunk in progress is written out at
least every ``flush_interval`` seconds, so a recorder killed with ``SIGKILL`` loses at most
that much; the file is then a valid MCAP prefix without summary, which a streaming reader
(``mcap.reader.NonSeekingReader``) reads up to the cut. :meth:`McapRecorder.close` writes
the summary, statistics and indexes. Every public method is thread safe.

Memory: until the summary is written, the ``mcap`` library's writer keeps one chunk index
per chunk (a dataclass with a dict of per-channel message-index offsets, about 0.9 kB with
nine channels); nothing grows per message (the message indexes are per chunk and the
statistics are counters). With a chunk every ``flush_interval`` at least, that is a steady
growth of a long recording: 6.8 MB/h at two chunks a second, 50 MB/h at the 15 a second
of a bag of whole-horizon policies. :class:`_PackedChunkIndexes` keeps each chunk index
as the bytes of its summary record instead (about 200 bytes with nine channels, 1.4 MB/h
at two chunks a second), which the summary then copies as they are.
"""
from __future__ import annotations

import os
import struct
import threading
import time
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mcap.data_stream import RecordBuilder
from mcap.records import ChunkIndex
from mcap.writer import CompressionType, Writer

from i2c_ros.bag.rosbag2 import (
    METADATA_RECORD,
    TopicMetadata,
    bag_metadata,
    qos_profile_dict,
    yaml_dump,
)
from i2c_ros.bag.schemas import message_definition, ros_type_name, starts_with_header, type_hash

LIBRARY = 'i2c_ros.recorder/0.1.0'


def header_stamp_ns(data: bytes | bytearray | memoryview) -> int:
    """``header.stamp`` (ns) of a CDR message whose first field is a ``std_msgs/Header``.

    Returns 0 if ``data`` is too short. The encapsulation's second byte gives the byte
    order (odd: little endian); the stamp follows the 4-byte encapsulation header.
    """
    if len(data) < 12:
        return 0
    order = '<' if data[1] & 1 else '>'
    sec, nanosec = struct.unpack_from(order + 'iI', data, 4)
    return int(sec) * 1_000_000_000 + int(nanosec)


class _RecordBytes:
    """Records already serialised, written into the summary as they are."""

    def __init__(self, data: bytes) -> None:
        self._data = data

    def write(self, stream: RecordBuilder) -> None:
        stream.write(self._data)


class _PackedChunkIndexes:
    """The writer's list of chunk indexes, kept as the bytes of their summary records.

    The writer appends a ``ChunkIndex`` after each chunk and, at ``finish``, iterates over
    the list to write each one into the summary: here each is serialised at once (the
    record the summary gets) and the iteration yields them all as one block of records.
    """

    def __init__(self) -> None:
        self._records = bytearray()
        self.count = 0

    def append(self, index: ChunkIndex) -> None:
        builder = RecordBuilder()
        index.write(builder)
        self._records += builder.end()
        self.count += 1

    def __len__(self) -> int:
        return self.count

    def __iter__(self) -> Iterator[_RecordBytes]:
        if self._records:
            yield _RecordBytes(bytes(self._records))


_CHUNK_INDEXES = '_Writer__chunk_indices'
"""The attribute of ``mcap.writer.Writer`` (1.x) holding its chunk indexes."""


def pack_chunk_indexes(writer: Writer) -> bool:
    """Keep ``writer``'s chunk indexes as bytes (:class:`_PackedChunkIndexes`).

    Returns whether it could: a writer without that (private) list, or with indexes in it
    already, is left as it is and keeps its objects.
    """
    held = getattr(writer, _CHUNK_INDEXES, None)
    if not isinstance(held, list) or held:
        return False
    setattr(writer, _CHUNK_INDEXES, _PackedChunkIndexes())
    return True


@dataclass
class _Channel:
    channel_id: int
    has_header: bool
    topic: TopicMetadata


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
        self.packed_indexes = pack_chunk_indexes(self._writer)
        self._writer.start(profile='ros2', library=library)
        self._writer.flush()
        self._channels: dict[str, _Channel] = {}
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
            known = self._channels.get(topic)
            if known is not None:
                if known.topic.type_name != type_name:
                    raise ValueError(f'topic {topic} is recorded as {known.topic.type_name}, '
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
            self._channels[topic] = _Channel(channel_id, starts_with_header(definition),
                                             TopicMetadata(topic, type_name, profiles, digest))
            return channel_id

    def has_topic(self, topic: str) -> bool:
        """Whether ``topic`` has been registered."""
        with self._lock:
            return topic in self._channels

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
            entry = self._channels.get(topic)
            if entry is None:
                raise KeyError(f'topic {topic!r} is not registered; call add_topic first')
            publish = 0
            if entry.has_header:
                publish = header_stamp_ns(data)
            if publish <= 0:
                publish = log_time_ns if publish_time_ns is None else publish_time_ns
            self._writer.add_message(entry.channel_id, int(log_time_ns), bytes(data),
                                     int(publish), int(sequence) & 0xFFFFFFFF)
            entry.topic.message_count += 1
            if self._first_log_ns is None or log_time_ns < self._first_log_ns:
                self._first_log_ns = int(log_time_ns)
            self._last_log_ns = max(self._last_log_ns, int(log_time_ns))
            self._flush_if_due_locked()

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
            return {name: c.topic.message_count for name, c in self._channels.items()}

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
                metadata = bag_metadata(self.path.name, [c.topic for c in self._channels.values()],
                                        self._first_log_ns, self._last_log_ns, self.ros_distro)
                self._writer.add_metadata(METADATA_RECORD, {
                    'serialized_metadata': yaml_dump(metadata),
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


__all__ = ['LIBRARY', 'McapRecorder', 'header_stamp_ns', 'pack_chunk_indexes']
