"""Read rosbag2 MCAP bags written by :class:`jaw_tasks.bag.writer.BagWriter` (or rosbag2).

The file is read front to back with mcap's non-seeking stream reader, chunk by
chunk, checking chunk CRCs, so a file whose writer was killed can still be read
up to its last complete chunk (``allow_truncated=True``). Messages stay raw CDR
bytes: the graph's own decoders read them (:mod:`jaw_tasks.wire.messages`) with no ROS
installation; :func:`jaw_tasks.ros.message_types.decode_topic` turns them into rclpy message
objects.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

import yaml
from mcap.exceptions import (
    EndOfFile,
    InvalidMagic,
    McapError,
    RecordLengthLimitExceeded,
)
from mcap.records import Channel, Chunk, Header, Message, Metadata, Schema, Statistics
from mcap.stream_reader import StreamReader, breakup_chunk

from jaw_tasks.core.errors import BagError, InputError

if TYPE_CHECKING:
    from collections.abc import Mapping

__all__ = ['BagContents', 'BagRecord', 'TopicInfo', 'read_bag']

try:
    from zstandard import ZstdError as _ZstdError
except ImportError:  # pragma: no cover - mcap needs zstandard for zstd chunks anyway
    _ZstdError = McapError  # type: ignore[assignment,misc]

# Everything the stream reader raises on bytes that are cut off or damaged.
_DAMAGE = (McapError, ValueError, struct.error, _ZstdError, KeyError)


class TopicInfo(NamedTuple):
    """One topic (MCAP channel) of a bag."""

    name: str
    type_name: str
    """Full ROS type name, ``pkg/msg/Type``."""
    offered_qos_profiles: str
    """YAML list of offered QoS profiles, as stored in the channel metadata."""
    type_hash: str
    """``RIHS01_...`` type hash from the channel metadata ('' if absent)."""


class BagRecord(NamedTuple):
    """One message as stored: times, sequence number and raw CDR bytes."""

    log_time_ns: int
    publish_time_ns: int
    sequence: int
    data: bytes


@dataclass(frozen=True)
class BagContents:
    """Everything read from a bag.

    Attributes
    ----------
    path
        The bag folder or ``.mcap`` file that was read.
    topics
        Topics in channel order.
    records
        Per topic name, its messages in file order.
    truncated
        True if a file ended early or was damaged and only its complete chunks
        were read (only with ``allow_truncated=True``).
    problem
        What was wrong with the file when ``truncated``; otherwise None.
    serialized_metadata
        The rosbag2 metadata YAML from the ``rosbag2`` metadata record, or None.
    """

    path: Path
    topics: tuple[TopicInfo, ...]
    records: Mapping[str, tuple[BagRecord, ...]]
    truncated: bool = False
    problem: str | None = None
    serialized_metadata: str | None = None
    _by_name: dict[str, TopicInfo] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        """Index the topics by name."""
        object.__setattr__(self, '_by_name', {t.name: t for t in self.topics})

    def topic(self, name: str) -> TopicInfo:
        """Return the topic called ``name``; BagError if the bag has none."""
        try:
            return self._by_name[name]
        except KeyError:
            msg = f'{self.path}: no topic {name!r} (topics: {sorted(self._by_name)})'
            raise BagError(msg) from None

    def message_count(self, topic: str | None = None) -> int:
        """Return the number of messages of one topic, or of all topics."""
        if topic is None:
            return sum(len(r) for r in self.records.values())
        return len(self.records[self.topic(topic).name])


def read_bag(path: Path | str, *, allow_truncated: bool = False) -> BagContents:
    """Read a bag folder (``metadata.yaml`` and ``*.mcap``) or one ``.mcap`` file.

    Parameters
    ----------
    path
        Bag folder or MCAP file. A folder without ``metadata.yaml`` (its
        writer did not close it) is read from its ``*.mcap`` files.
    allow_truncated
        Instead of raising on a file that ends early or is damaged, return
        everything up to its last complete chunk and set ``truncated``.

    Raises
    ------
    BagError
        If a file is missing, is not MCAP, or (without ``allow_truncated``)
        is truncated or damaged. The message names the file.
    """
    path = Path(path)
    scans = [_scan(f, allow_truncated=allow_truncated) for f in _mcap_files(path)]
    topics: dict[str, TopicInfo] = {}
    records: dict[str, list[BagRecord]] = {}
    for scan in scans:
        for info in scan.topics:
            known = topics.setdefault(info.name, info)
            if known.type_name != info.type_name:
                msg = f'{scan.path}: topic {info.name!r} is {info.type_name}, ' \
                      f'elsewhere {known.type_name}'
                raise BagError(msg)
            records.setdefault(info.name, []).extend(scan.records.get(info.name, ()))
    problems = [f'{s.path.name}: {s.problem}' for s in scans if s.problem]
    return BagContents(path, tuple(topics.values()),
                       {name: tuple(r) for name, r in records.items()},
                       truncated=bool(problems), problem='; '.join(problems) or None,
                       serialized_metadata=next((s.metadata for s in scans if s.metadata),
                                                None))


#: The first bytes of every MCAP file.
MCAP_MAGIC = b'\x89MCAP0\r\n'


def check_bag_path(path: Path | str) -> None:
    """Refuse ``path`` as a command's input bag before anything runs: missing, no bag, or not MCAP.

    Raises
    ------
    InputError
        ``path`` is neither a bag folder (``metadata.yaml`` or ``*.mcap``) nor an MCAP file, or a
        file it names does not start as MCAP does; the message names the path.
    """
    try:
        files = _mcap_files(Path(path))
    except BagError as err:
        raise InputError(str(err)) from None
    for file in files:
        with open(file, 'rb') as handle:
            if handle.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
                raise InputError(f'{file}: not an MCAP file (no MCAP magic at its start)')


def _mcap_files(path: Path) -> list[Path]:
    if path.is_file():
        return [path]
    if not path.is_dir():
        msg = f'{path}: no such bag folder or file'
        raise BagError(msg)
    meta_path = path / 'metadata.yaml'
    if not meta_path.exists():
        if files := sorted(path.glob('*.mcap')):
            return files
        msg = f'{path}: neither metadata.yaml nor an .mcap file in the folder'
        raise BagError(msg)
    try:
        info = yaml.safe_load(meta_path.read_text(encoding='utf-8'))
        names = info['rosbag2_bagfile_information']['relative_file_paths']
        files = [path / Path(name).name for name in names]
    except (OSError, yaml.YAMLError, KeyError, TypeError) as err:
        msg = f'{meta_path}: not a rosbag2 metadata file: {err!r}'
        raise BagError(msg) from err
    if missing := [f.name for f in files if not f.is_file()]:
        msg = f'{meta_path}: lists files that do not exist: {missing}'
        raise BagError(msg)
    return files


@dataclass
class _Scan:
    path: Path
    topics: list[TopicInfo] = field(default_factory=list)
    records: dict[str, list[BagRecord]] = field(default_factory=dict)
    metadata: str | None = None
    problem: str | None = None


def _scan(path: Path, *, allow_truncated: bool) -> _Scan:
    """Read one MCAP file record by record; see :func:`read_bag`."""
    scan = _Scan(path)
    size = path.stat().st_size
    schemas: dict[int, str] = {}
    channels: dict[int, str] = {}
    good_bytes, chunk_end_ns, start_ns, stats_count = 0, None, None, None
    with path.open('rb') as stream:
        reader = StreamReader(stream, emit_chunks=True, validate_crcs=True,
                              record_size_limit=size)
        try:
            for record in reader.records:
                if good_bytes == 0 and not isinstance(record, Header):
                    msg = f'{path}: not an MCAP file (first record is not a header)'
                    raise BagError(msg)
                inner = breakup_chunk(record, validate_crc=True) \
                    if isinstance(record, Chunk) else [record]
                for item in inner:
                    _take(scan, item, schemas, channels)
                if isinstance(record, Chunk):
                    chunk_end_ns = record.message_end_time
                    start_ns = record.message_start_time if start_ns is None else start_ns
                elif isinstance(record, Metadata) and record.name == 'rosbag2':
                    scan.metadata = record.metadata.get('serialized_metadata')
                elif isinstance(record, Statistics):
                    stats_count = record.message_count
                good_bytes = stream.tell()
        except _DAMAGE as err:
            cut = isinstance(err, (EndOfFile, struct.error, RecordLengthLimitExceeded))
            if good_bytes == 0:
                why = ('empty file' if size == 0 else 'bad magic bytes'
                       if isinstance(err, InvalidMagic) else 'file ends inside the header'
                       if cut else f'no valid header: {err!r}')
                msg = f'{path}: not an MCAP file ({why})'
                raise BagError(msg) from err
            if cut:  # a record runs past the end of the file
                what = f'truncated after {good_bytes} of {size} bytes'
            else:
                what = f'damaged after {good_bytes} of {size} bytes ({err!r})'
            where = 'no complete chunk' if chunk_end_ns is None else \
                f'last complete chunk at t={(chunk_end_ns - (start_ns or 0)) / 1e9:.3f} s'
            if not allow_truncated:
                msg = (f'{path}: {what} ({where}); `jaw-lab bag repair {path.parent}` recovers the '
                       'complete chunks (read_bag(..., allow_truncated=True) reads them)')
                raise BagError(msg) from err
            scan.problem = f'{what} ({where})'
            return scan
    count = sum(len(r) for r in scan.records.values())
    if stats_count is not None and stats_count != count:
        msg = f'{path}: statistics record counts {stats_count} messages, file holds {count}'
        raise BagError(msg)
    return scan


def _take(scan: _Scan, record: object, schemas: dict[int, str],
          channels: dict[int, str]) -> None:
    """Add one schema, channel or message record to a scan."""
    if isinstance(record, Message):
        topic = channels[record.channel_id]  # KeyError: message before its channel
        scan.records[topic].append(BagRecord(record.log_time, record.publish_time,
                                             record.sequence, record.data))
    elif isinstance(record, Schema):
        schemas[record.id] = record.name
    elif isinstance(record, Channel) and record.id not in channels:
        channels[record.id] = record.topic
        if record.topic not in scan.records:  # one topic per name, as rosbag2 writes
            meta = record.metadata
            scan.topics.append(TopicInfo(record.topic, schemas.get(record.schema_id, ''),
                                         meta.get('offered_qos_profiles', ''),
                                         meta.get('topic_type_hash', '')))
            scan.records[record.topic] = []

