"""A streaming reader of MCAP bags (ROS 2 CDR with ``ros2msg`` schemas).

The reader walks the file record by record (:class:`mcap.stream_reader.StreamReader`), so
memory stays bounded by one chunk whatever the size of the bag. Messages come in file order
with each chunk's messages sorted by log time (recorders write chunks in receive order).
Decoding is lazy: :attr:`BagMessage.message` decodes with ``mcap_ros2`` on first access,
so a consumer pays only for the messages it looks at.

Every problem with the input is a :class:`BagError` with a one-line message. A file cut
short (for example a recorder killed by ``SIGKILL``) is not an error: the reader yields
every message before the cut, sets :attr:`BagReader.truncated` and reports a warning
through the ``on_warning`` callback. Garbage inside the file (a bad chunk, a failed CRC,
an unknown channel) is an error. A path may be an ``.mcap`` file or a rosbag2 directory
(its ``metadata.yaml`` gives the order of the files, otherwise the ``*.mcap`` files are
taken in natural order).
"""
from __future__ import annotations

import os
import re
import struct
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from mcap.exceptions import EndOfFile, McapError
from mcap.reader import SeekingReader
from mcap.records import Channel, Chunk, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import MAGIC_SIZE, StreamReader, breakup_chunk
from mcap_ros2.decoder import DecoderFactory

MCAP_MAGIC = b'\x89MCAP0\r\n'

Progress = Callable[[int, int], None]
Warn = Callable[[str], None]


class BagError(Exception):
    """Any problem with a bag: missing, empty, not MCAP, corrupt or undecodable."""


def normalize_topic(name: str) -> str:
    """Strip leading slashes from a topic name, so that ``/state`` and ``state`` match."""
    return name.lstrip('/')


@dataclass(frozen=True)
class TopicInfo:
    """A recorded topic: name as recorded, message type and message encoding."""

    name: str
    schema_name: str
    message_encoding: str
    schema_encoding: str


class BagMessage:
    """One recorded message: topic, type, times (ns), raw bytes and lazy decoding."""

    __slots__ = ('topic', 'schema_name', 'log_time', 'publish_time', 'data',
                 'message_encoding', '_decode', '_decoded', '_file')

    def __init__(self, topic: str, schema_name: str, log_time: int, publish_time: int,
                 data: bytes, message_encoding: str,
                 decode: Callable[[bytes], Any] | None, file: str) -> None:
        self.topic = topic
        self.schema_name = schema_name
        self.log_time = log_time
        self.publish_time = publish_time
        self.data = data
        self.message_encoding = message_encoding
        self._decode = decode
        self._decoded: Any = None
        self._file = file

    @property
    def key(self) -> str:
        """Return the topic name without leading slashes (see :func:`normalize_topic`)."""
        return normalize_topic(self.topic)

    @property
    def message(self) -> Any:
        """Return the decoded message (attribute access as in ROS); raises :class:`BagError`."""
        if self._decoded is None:
            if self._decode is None:
                raise BagError(
                    f'{self._file}: cannot decode {self.schema_name or "schema-less"} messages '
                    f'on {self.topic} (encoding {self.message_encoding!r})')
            try:
                self._decoded = self._decode(self.data)
            except Exception as err:  # noqa: BLE001 - any decoder failure is a bad message
                raise BagError(f'{self._file}: cannot decode a {self.schema_name} message on '
                               f'{self.topic} at log time {self.log_time} ns: {err}') from None
        return self._decoded


def _natural_key(path: Path) -> list[object]:
    return [int(p) if p.isdigit() else p for p in re.split(r'(\d+)', path.name)]


def bag_files(path: str | os.PathLike[str]) -> list[Path]:
    """List the MCAP files of a bag path (a file or a rosbag2 directory); :class:`BagError`."""
    p = Path(path)
    if not p.exists():
        raise BagError(f'{p}: no such file or directory')
    if p.is_file():
        return [p]
    if not p.is_dir():
        raise BagError(f'{p}: not a regular file or directory')
    files: list[Path] = []
    meta = p / 'metadata.yaml'
    if meta.is_file():
        try:
            import yaml

            info = yaml.safe_load(meta.read_text()) or {}
            rel = info.get('rosbag2_bagfile_information', {}).get('relative_file_paths', [])
            files = [p / r for r in rel if (p / r).is_file() and str(r).endswith('.mcap')]
        except Exception:  # noqa: BLE001 - a broken metadata.yaml: fall back to globbing
            files = []
    if not files:
        files = sorted(p.glob('*.mcap'), key=_natural_key)
    if not files:
        raise BagError(f'{p}: directory holds no .mcap files')
    return files


def _check_file(path: Path) -> int:
    """Return the size of ``path`` after checking its MCAP magic; raises :class:`BagError`."""
    try:
        size = path.stat().st_size
        with path.open('rb') as f:
            head = f.read(MAGIC_SIZE)
    except OSError as err:
        raise BagError(f'{path}: cannot read: {err.strerror or err}') from None
    if size == 0:
        raise BagError(f'{path}: file is empty (0 bytes)')
    if head != MCAP_MAGIC[: len(head)] or (len(head) < MAGIC_SIZE and size >= MAGIC_SIZE):
        raise BagError(f'{path}: not an MCAP file (bad magic bytes)')
    if len(head) < MAGIC_SIZE:
        raise BagError(f'{path}: file is truncated inside the MCAP magic ({size} bytes)')
    return size


@dataclass
class _FileState:
    """Per-file bookkeeping while streaming."""

    path: Path
    size: int
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    decoders: dict[int, Callable[[bytes], Any] | None] = field(default_factory=dict)
    factory: DecoderFactory = field(default_factory=DecoderFactory)
    complete: bool = False


def _ignore(_: int) -> None:
    """Do nothing (a callback)."""


def _iter_records(state: _FileState, f: IO[bytes], on_truncated: Callable[[int], None],
                  on_progress: Callable[[int], None]) -> Iterator[object]:
    """Yield the top-level records of one file (chunks not opened)."""
    records = StreamReader(f, emit_chunks=True).records
    while True:
        try:
            record = next(records)
        except StopIteration:
            state.complete = True
            return
        except (EndOfFile, struct.error):
            on_truncated(f.tell())
            return
        except (McapError, ValueError, UnicodeDecodeError, MemoryError, OSError) as err:
            raise BagError(f'{state.path}: corrupt MCAP data near byte {f.tell()}: '
                           f'{err}') from None
        on_progress(f.tell())
        yield record


def _chunk_records(state: _FileState, f: IO[bytes], chunk: Chunk) -> list[object]:
    """Return the records inside a chunk (CRC checked); :class:`BagError` if damaged."""
    try:
        return list(breakup_chunk(chunk, validate_crc=True))
    except Exception as err:  # noqa: BLE001 - decompression, CRC and parse errors alike
        raise BagError(f'{state.path}: corrupt chunk ending near byte {f.tell()}: '
                       f'{err or type(err).__name__}') from None


class BagReader:
    """Streams the messages of one bag (see the module docstring).

    ``on_warning`` receives one line per warning (truncation, undecodable schema);
    ``progress`` receives ``(bytes done, bytes total)`` as records are read.
    """

    def __init__(self, path: str | os.PathLike[str], on_warning: Warn | None = None,
                 progress: Progress | None = None) -> None:
        self.path = Path(path)
        self.files = bag_files(self.path)
        self.sizes = [_check_file(f) for f in self.files]
        self.total_bytes = sum(self.sizes)
        self.on_warning = on_warning
        self.progress = progress
        self.truncated = False
        self.warnings: list[str] = []
        self.metadata: dict[str, dict[str, str]] = {}
        self.message_count = 0
        self.profile = ''
        self.library = ''

    def _warn(self, text: str) -> None:
        self.warnings.append(text)
        if self.on_warning is not None:
            self.on_warning(text)

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[BagMessage]:
        """Yield every message of the bag (or of ``topics`` only, slash-insensitive)."""
        wanted = None if topics is None else {normalize_topic(t) for t in topics}
        self.truncated = False
        self.message_count = 0
        done = 0
        for path, size in zip(self.files, self.sizes, strict=True):
            state = _FileState(path, size)
            with path.open('rb') as f:
                for msg in self._file_messages(state, f, done, wanted):
                    self.message_count += 1
                    yield msg
            done += size
        if self.progress is not None:
            self.progress(self.total_bytes, self.total_bytes)
        if self.message_count == 0 and self.truncated:
            raise BagError(f'{self.path}: no readable messages before the file ends '
                           '(truncated or corrupt)')

    def _records(self, state: _FileState, f: IO[bytes], done: int) -> Iterator[object]:
        """Yield the top-level records of one file; a cut-short file ends with a warning."""
        def truncated(where: int) -> None:
            self.truncated = True
            self._warn(f'{state.path} is cut short: it ends inside a record at byte {where} '
                       '(no footer); using the messages before the cut')

        def progress(where: int) -> None:
            if self.progress is not None:
                self.progress(done + where, self.total_bytes)

        return _iter_records(state, f, truncated, progress)

    def _file_messages(self, state: _FileState, f: IO[bytes], done: int,
                       wanted: set[str] | None) -> Iterator[BagMessage]:
        for record in self._records(state, f, done):
            if isinstance(record, Chunk):
                inner = _chunk_records(state, f, record)
                pending: list[BagMessage] = []
                for sub in inner:
                    msg = self._handle(state, sub, wanted)
                    if msg is not None:
                        pending.append(msg)
                pending.sort(key=lambda m: m.log_time)
                yield from pending
            else:
                msg = self._handle(state, record, wanted)
                if msg is not None:
                    yield msg

    def _handle(self, state: _FileState, record: object,
                wanted: set[str] | None) -> BagMessage | None:
        if isinstance(record, Message):
            channel = state.channels.get(record.channel_id)
            if channel is None:
                raise BagError(f'{state.path}: corrupt: message on unknown channel '
                               f'{record.channel_id}')
            if wanted is not None and normalize_topic(channel.topic) not in wanted:
                return None
            schema = state.schemas.get(channel.schema_id)
            return BagMessage(channel.topic, schema.name if schema else '', record.log_time,
                              record.publish_time, record.data, channel.message_encoding,
                              self._decoder(state, channel), str(state.path))
        if isinstance(record, Schema):
            state.schemas[record.id] = record
        elif isinstance(record, Channel):
            if record.schema_id != 0 and record.schema_id not in state.schemas:
                raise BagError(f'{state.path}: corrupt: channel {record.topic!r} refers to '
                               f'unknown schema {record.schema_id}')
            state.channels[record.id] = record
        elif isinstance(record, Metadata):
            self.metadata[record.name] = dict(record.metadata)
        elif isinstance(record, Header):
            self.profile, self.library = record.profile, record.library
        elif isinstance(record, Footer):
            state.complete = True
        return None

    def _decoder(self, state: _FileState, channel: Channel) -> Callable[[bytes], Any] | None:
        if channel.id in state.decoders:
            return state.decoders[channel.id]
        schema = state.schemas.get(channel.schema_id)
        decoder = None
        try:
            decoder = state.factory.decoder_for(channel.message_encoding, schema)
        except Exception as err:  # noqa: BLE001 - a schema mcap_ros2 cannot parse
            self._warn(f'{state.path}: cannot parse the schema of {channel.topic}: {err}')
        if decoder is None and schema is not None:
            self._warn(f'{state.path}: messages on {channel.topic} ({schema.name}, '
                       f'{channel.message_encoding}/{schema.encoding}) cannot be decoded')
        state.decoders[channel.id] = decoder
        return decoder

    def read_metadata(self) -> dict[str, dict[str, str]]:
        """Return all metadata records (name -> string map) without decoding messages.

        Uses the summary's metadata index when the file is complete, else scans the records
        (chunks are skipped, not decompressed).
        """
        found: dict[str, dict[str, str]] = {}
        for path, size in zip(self.files, self.sizes, strict=True):
            with path.open('rb') as f:
                try:
                    summary = SeekingReader(f).get_summary()
                except Exception:  # noqa: BLE001 - no usable summary: scan instead
                    summary = None
                if summary is not None:
                    f.seek(0)
                    try:
                        for m in SeekingReader(f).iter_metadata():
                            found[m.name] = dict(m.metadata)
                        continue
                    except Exception:  # noqa: BLE001 - fall back to the scan below
                        f.seek(0)
                f.seek(0)
                state = _FileState(path, size)
                for record in _iter_records(state, f, _ignore, _ignore):
                    if isinstance(record, Metadata):
                        found[record.name] = dict(record.metadata)
        return found

    def topics(self) -> dict[str, TopicInfo]:
        """Return the recorded topics (name -> :class:`TopicInfo`), from the summary or a scan."""
        found: dict[str, TopicInfo] = {}
        for path, size in zip(self.files, self.sizes, strict=True):
            with path.open('rb') as f:
                summary = None
                try:
                    summary = SeekingReader(f).get_summary()
                except Exception:  # noqa: BLE001 - truncated: scan below
                    summary = None
                if summary is not None and summary.channels:
                    for ch in summary.channels.values():
                        schema = summary.schemas.get(ch.schema_id)
                        found.setdefault(ch.topic, TopicInfo(
                            ch.topic, schema.name if schema else '', ch.message_encoding,
                            schema.encoding if schema else ''))
                    continue
                f.seek(0)
                state = _FileState(path, size)
                for record in _iter_records(state, f, _ignore, _ignore):
                    subs = _chunk_records(state, f, record) if isinstance(record, Chunk) \
                        else [record]
                    for sub in subs:
                        if isinstance(sub, Schema):
                            state.schemas[sub.id] = sub
                        elif isinstance(sub, Channel):
                            schema = state.schemas.get(sub.schema_id)
                            found.setdefault(sub.topic, TopicInfo(
                                sub.topic, schema.name if schema else '',
                                sub.message_encoding, schema.encoding if schema else ''))
        return found


def open_bag(path: str | os.PathLike[str], on_warning: Warn | None = None,
             progress: Progress | None = None) -> BagReader:
    """Open ``path`` as a :class:`BagReader`; raises :class:`BagError` if it is no bag."""
    return BagReader(path, on_warning=on_warning, progress=progress)


def is_mcap_bytes(data: bytes) -> bool:
    """Tell whether ``data`` starts with the MCAP magic."""
    return data[:MAGIC_SIZE] == MCAP_MAGIC


__all__ = ['BagError', 'BagMessage', 'BagReader', 'TopicInfo', 'bag_files', 'is_mcap_bytes',
           'normalize_topic', 'open_bag']
