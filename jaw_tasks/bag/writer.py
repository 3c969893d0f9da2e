"""Write rosbag2-layout bags: a folder with ``<name>_0.mcap`` and ``metadata.yaml``.

The MCAP file follows what rosbag2's MCAP storage plugin writes in ROS 2 Jazzy:
header profile ``ros2``, one ``ros2msg`` schema per type (see
:mod:`jaw_tasks.wire.msgdefs`), one ``cdr`` channel per topic with metadata
``offered_qos_profiles`` and ``topic_type_hash``, raw CDR messages, and on close
a metadata record ``rosbag2`` whose ``serialized_metadata`` is the bag metadata
(version 9). Chunks are zstd-compressed by default.
"""

from __future__ import annotations

import contextlib
import os
from importlib.metadata import version
from importlib.util import find_spec
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, NamedTuple

import yaml
from mcap.exceptions import McapError
from mcap.writer import CompressionType, Writer

from jaw_tasks.core.errors import RecorderError
from jaw_tasks.wire.msgdefs import message_definition

if TYPE_CHECKING:
    from types import TracebackType
    from typing import BinaryIO

__all__ = ['DEFAULT_QOS_PROFILES_YAML', 'METADATA_VERSION', 'BagWriter']

METADATA_VERSION = 9
"""rosbag2 metadata version written (the one of ROS 2 Jazzy)."""

_INFINITE = '    sec: 9223372036\n    nsec: 854775807\n'
DEFAULT_QOS_PROFILES_YAML = (
    '- history: unknown\n  depth: 0\n  reliability: reliable\n  durability: volatile\n'
    f'  deadline:\n{_INFINITE}  lifespan:\n{_INFINITE}  liveliness: automatic\n'
    f'  liveliness_lease_duration:\n{_INFINITE}  avoid_ros_namespace_conventions: false\n'
)
"""One reliable, volatile publisher, as rosbag2 records a default rclpy publisher.

DDS discovery does not carry history and depth, so rosbag2 records them as
``unknown`` and ``0``; the durations are ``RMW_DURATION_INFINITE``.
"""

# compression name: (mcap option, Python module it needs)
_COMPRESSION = {'zstd': (CompressionType.ZSTD, 'zstandard'),
                'lz4': (CompressionType.LZ4, 'lz4'), 'none': (CompressionType.NONE, None)}
_LIBRARY = f'jaw_lab jaw_tasks.bag.writer (mcap-python {version("mcap")})'


class _Topic(NamedTuple):
    channel_id: int
    type_name: str
    qos_profiles_yaml: str
    type_hash: str


class BagWriter:
    """Context manager that writes one rosbag2 bag folder.

    ``BagWriter(folder)`` only validates; ``open()`` (or ``with``) creates
    ``folder`` and ``folder/<folder.name>_0.mcap``; ``close()`` (or leaving the
    ``with`` block, also by an exception) writes the summary, the ``rosbag2``
    metadata record and ``folder/metadata.yaml``. A writer cannot be reopened.

    Crash safety: right after the ``write`` that makes the open chunk hold
    ``flush_every_messages`` messages, span ``flush_interval_ns`` of log time
    from its first message, or exceed ``chunk_size`` bytes uncompressed, the
    chunk is compressed and handed to the operating system. A process killed at
    any point, even by SIGKILL, leaves a file from which
    ``read_bag(..., allow_truncated=True)`` recovers every message of every
    chunk handed over. Of the messages whose ``write`` returned, only those of
    the last chunk can be lost: fewer than ``flush_every_messages``, and (with
    non-decreasing log times) all logged less than ``flush_interval_ns`` before
    the last one. The file is not fsynced unless ``flush(fsync=True)`` is
    called: an operating-system crash or power loss can lose more.

    Parameters
    ----------
    folder
        Bag folder to create; must not exist.
    compression
        Chunk compression: ``'zstd'`` (default), ``'lz4'`` or ``'none'``.
    chunk_size
        Uncompressed size (bytes) above which mcap closes a chunk.
    flush_every_messages
        Close the open chunk when it holds this many messages.
    flush_interval_ns
        Close the open chunk when its log times span this long (ns).
    """

    def __init__(self, folder: Path | str, *,
                 compression: Literal['zstd', 'lz4', 'none'] = 'zstd',
                 chunk_size: int = 768 * 1024, flush_every_messages: int = 1000,
                 flush_interval_ns: int = 500_000_000) -> None:
        if compression not in _COMPRESSION:
            msg = f'compression {compression!r} is not one of {sorted(_COMPRESSION)}'
            raise RecorderError(msg)
        if (module := _COMPRESSION[compression][1]) and find_spec(module) is None:
            msg = f'compression {compression!r} needs the Python package {module!r}'
            raise RecorderError(msg)
        for name, value in (('chunk_size', chunk_size),
                            ('flush_every_messages', flush_every_messages),
                            ('flush_interval_ns', flush_interval_ns)):
            if not isinstance(value, int) or value < 1:
                msg = f'{name} must be a positive integer, got {value!r}'
                raise RecorderError(msg)
        self.folder = Path(folder)
        self.mcap_path = self.folder / f'{self.folder.name}_0.mcap'
        self._refuse_existing()
        self._options = (_COMPRESSION[compression][0], chunk_size)
        self._flush_every = flush_every_messages
        self._flush_interval_ns = flush_interval_ns
        self._state: Literal['new', 'open', 'closed'] = 'new'
        self._file: BinaryIO | None = None
        self._writer: Writer | None = None
        self._schemas: dict[str, int] = {}
        self._topics: dict[str, _Topic] = {}
        self._counts: dict[str, int] = {}
        self._start_ns, self._end_ns = 2**64, 0
        self._chunk_messages, self._chunk_start_ns, self._file_pos = 0, 0, 0

    @property
    def message_count(self) -> int:
        """Number of messages written so far."""
        return sum(self._counts.values())

    def open(self) -> None:
        """Create the bag folder and start the MCAP file.

        Raises
        ------
        RecorderError
            If the writer was opened before, or the folder exists or cannot be created.
        """
        if self._state != 'new':
            msg = f'bag {self.folder} is already open' if self._state == 'open' else (
                f'bag {self.folder} was closed; a BagWriter cannot be reopened')
            raise RecorderError(msg)
        self._refuse_existing()
        try:
            self.folder.mkdir(parents=True)
            self._file = self.mcap_path.open('xb')
            compression, chunk_size = self._options
            self._writer = Writer(self._file, chunk_size=chunk_size, compression=compression)
            self._writer.start(profile='ros2', library=_LIBRARY)
            self._file.flush()  # a crash from here on leaves a recognisable MCAP file
            self._file_pos = self._file.tell()
        except FileExistsError as err:
            msg = f'{self.folder} exists already, not overwriting'
            raise RecorderError(msg) from err
        except (OSError, McapError) as err:
            msg = f'cannot create bag {self.folder}: {err}'
            raise RecorderError(msg) from err
        self._state = 'open'

    def add_topic(self, topic: str, type_name: str,
                  qos_profiles_yaml: str = DEFAULT_QOS_PROFILES_YAML) -> int:
        """Register a topic: its schema (once per type) and its channel.

        Parameters
        ----------
        topic
            Absolute topic name, e.g. ``'/joint_states'``.
        type_name
            Full ROS type name, e.g. ``'sensor_msgs/msg/JointState'``.
        qos_profiles_yaml
            YAML list of the offered QoS profiles, in rosbag2's version 9 form.

        Returns
        -------
        int
            The MCAP channel id; the existing one if the topic was added before
            with the same type and QoS.

        Raises
        ------
        RecorderError
            If the writer is not open, the topic exists with another type or QoS,
            the type is unknown, or the QoS text is not a YAML list.
        """
        writer = self._require_open()
        if (known := self._topics.get(topic)) is not None:
            if known.type_name != type_name:
                msg = f'topic {topic!r} was already added as {known.type_name}, not {type_name}'
                raise RecorderError(msg)
            if known.qos_profiles_yaml != qos_profiles_yaml:
                msg = f'topic {topic!r} was already added as {type_name} with other QoS'
                raise RecorderError(msg)
            return known.channel_id
        if not topic.startswith('/'):
            msg = f'topic name {topic!r} must be absolute (start with "/")'
            raise RecorderError(msg)
        _parse_qos(topic, qos_profiles_yaml)
        definition = message_definition(type_name)
        if (schema_id := self._schemas.get(type_name)) is None:
            schema_id = writer.register_schema(type_name, definition.encoding,
                                               definition.text.encode('utf-8'))
            self._schemas[type_name] = schema_id
        channel_id = writer.register_channel(topic, 'cdr', schema_id, {
            'offered_qos_profiles': qos_profiles_yaml, 'topic_type_hash': definition.type_hash})
        self._topics[topic] = _Topic(channel_id, type_name, qos_profiles_yaml,
                                     definition.type_hash)
        self._counts[topic] = 0
        return channel_id

    def write(self, topic: str, data: bytes, log_time_ns: int,
              publish_time_ns: int | None = None, *, sequence: int | None = None) -> None:
        """Write one serialized message, then apply the flush policy (see the class).

        Parameters
        ----------
        topic
            A topic registered with :meth:`add_topic`.
        data
            Raw CDR bytes, e.g. from ``rclpy.serialization.serialize_message``.
        log_time_ns
            Receive time (ns since the epoch, or since the start of a simulation).
        publish_time_ns
            Source time (ns); defaults to ``log_time_ns``.
        sequence
            Publication sequence number (uint32); defaults to 1, 2, 3, ... per topic.

        Raises
        ------
        RecorderError
            If the writer is not open, the topic was not added, ``data`` is not
            bytes, or a time or the sequence number is out of range.
        """
        writer = self._require_open()
        if (entry := self._topics.get(topic)) is None:
            msg = f'topic {topic!r} was not added; call add_topic() before write()'
            raise RecorderError(msg)
        if not isinstance(data, (bytes, bytearray, memoryview)):
            msg = f'data for {topic!r} must be bytes, got {type(data).__name__}'
            raise RecorderError(msg)
        publish_time_ns = log_time_ns if publish_time_ns is None else publish_time_ns
        count = self._counts[topic] + 1
        sequence = count % 2**32 if sequence is None else sequence
        if not (type(log_time_ns) is int and type(publish_time_ns) is int and type(sequence) is int
                and 0 <= log_time_ns < 2**64 and 0 <= publish_time_ns < 2**64 and 0 <= sequence < 2**32):
            _refuse_times(topic, log_time_ns, publish_time_ns, sequence)
        try:
            writer.add_message(entry.channel_id, log_time_ns, bytes(data), publish_time_ns, sequence)
        except OSError as err:  # mcap wrote a full chunk: a full disk
            msg = f'{self.mcap_path}: cannot write: {err.strerror or err}'
            raise RecorderError(msg) from err
        self._counts[topic] = count
        self._start_ns = min(self._start_ns, log_time_ns)
        self._end_ns = max(self._end_ns, log_time_ns)
        if self._chunk_messages == 0:
            self._chunk_start_ns = log_time_ns
        self._chunk_messages += 1
        if (self._chunk_messages >= self._flush_every
                or log_time_ns - self._chunk_start_ns >= self._flush_interval_ns
                or (self._file is not None and self._file.tell() != self._file_pos)):
            self.flush()  # the last test: mcap closed a chunk of chunk_size bytes

    def flush(self, *, fsync: bool = False) -> None:
        """Close the open chunk and hand all written data to the operating system.

        Parameters
        ----------
        fsync
            Also wait until the operating system has put the file on disk.

        Raises
        ------
        RecorderError
            If the writer is not open, or the file cannot be written (a full disk); the message
            names the file.
        """
        writer = self._require_open()
        try:
            writer.flush()
            if self._file is not None:
                if fsync:
                    os.fsync(self._file.fileno())
                self._file_pos = self._file.tell()
        except OSError as err:
            msg = f'{self.mcap_path}: cannot write: {err.strerror or err}'
            raise RecorderError(msg) from err
        self._chunk_messages = 0

    def close(self) -> None:
        """Finish the MCAP file and write ``metadata.yaml``; a second call does nothing.

        Raises
        ------
        RecorderError
            If the writer was never opened, or the files cannot be written.
        """
        if self._state == 'closed':
            return
        writer = self._require_open()
        self._state = 'closed'
        metadata = self._metadata()
        try:
            writer.flush()
            writer.add_metadata('rosbag2', {'serialized_metadata': _dump(metadata)})
            writer.finish()
            if self._file is not None:
                self._file.close()
        except (OSError, McapError) as err:
            if self._file is not None:
                with contextlib.suppress(OSError):  # the error is the one raised below
                    self._file.close()
            reason = err.strerror if isinstance(err, OSError) and err.strerror else err
            msg = f'cannot finish bag {self.folder}: {self.mcap_path.name}: {reason}'
            raise RecorderError(msg) from err
        tmp = self.folder / 'metadata.yaml.tmp'
        try:
            tmp.write_text(_dump({'rosbag2_bagfile_information': metadata}), encoding='utf-8')
            tmp.replace(self.folder / 'metadata.yaml')
        except OSError as err:
            msg = f'cannot write {self.folder / "metadata.yaml"}: {err}'
            raise RecorderError(msg) from err

    def __enter__(self) -> BagWriter:
        """Open the bag; see :meth:`open`."""
        self.open()
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 traceback: TracebackType | None) -> None:
        """Close the bag, also when the block raised; see :meth:`close`."""
        self.close()

    def _refuse_existing(self) -> None:
        if self.folder.exists():
            msg = f'{self.folder} exists already, not overwriting'
            raise RecorderError(msg)

    def _require_open(self) -> Writer:
        if self._state != 'open' or self._writer is None:
            msg = (f'bag {self.folder} is not open; call open() or use "with"'
                   if self._state == 'new' else f'bag {self.folder} is closed')
            raise RecorderError(msg)
        return self._writer

    def _metadata(self) -> dict[str, Any]:
        """Build rosbag2's BagMetadata (version 9) for what was written."""
        count = self.message_count
        start_ns = self._start_ns if count else 0
        duration_ns = self._end_ns - start_ns if count else 0
        times = {'starting_time': {'nanoseconds_since_epoch': start_ns},
                 'duration': {'nanoseconds': duration_ns}}
        topics = [{'topic_metadata': {
            'name': name, 'type': entry.type_name, 'serialization_format': 'cdr',
            'offered_qos_profiles': _parse_qos(name, entry.qos_profiles_yaml),
            'type_description_hash': entry.type_hash}, 'message_count': self._counts[name]}
            for name, entry in self._topics.items()]
        return {
            'version': METADATA_VERSION, 'storage_identifier': 'mcap',
            'duration': times['duration'], 'starting_time': times['starting_time'],
            'message_count': count, 'topics_with_message_count': topics,
            'compression_format': '', 'compression_mode': '',
            'relative_file_paths': [self.mcap_path.name],
            'files': [{'path': self.mcap_path.name, **times, 'message_count': count}],
            'custom_data': None, 'ros_distro': 'jazzy',
        }


def _parse_qos(topic: str, qos_profiles_yaml: str) -> list[Any]:
    """Parse offered QoS profiles; RecorderError unless a YAML list of mappings."""
    try:
        profiles = yaml.safe_load(qos_profiles_yaml)
    except yaml.YAMLError as err:
        msg = f'offered QoS profiles of {topic!r} are not valid YAML: {err}'
        raise RecorderError(msg) from err
    if profiles is None:
        return []
    if not isinstance(profiles, list) or not all(isinstance(p, dict) for p in profiles):
        msg = f'offered QoS profiles of {topic!r} must be a YAML list of mappings'
        raise RecorderError(msg)
    return profiles


def _dump(data: object) -> str:
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=False)


def _refuse_times(topic: str, log_time_ns: object, publish_time_ns: object, sequence: object) -> None:
    """Raise the RecorderError naming the first time or sequence number that is not a valid int."""
    for name, value, bits in (('log_time_ns', log_time_ns, 64), ('publish_time_ns', publish_time_ns, 64),
                              ('sequence', sequence, 32)):
        if not isinstance(value, int) or isinstance(value, bool) or not 0 <= value < 2**bits:
            msg = f'{name} for {topic!r} must be an int in [0, 2**{bits}), got {value!r}'
            raise RecorderError(msg)
    msg = f'times for {topic!r} must be plain ints, got {log_time_ns!r}, {publish_time_ns!r}, {sequence!r}'
    raise RecorderError(msg)
