"""Minimal little-endian CDR (XCDR1, as rmw_fastrtps_cpp writes ROS 2 messages) writer and reader.

The graph's per-step messages are encoded and decoded here instead of through rclpy message
objects: building, converting and serializing a ``sensor_msgs/JointState`` through rclpy costs
~35 µs, taking and deserializing one ~35 µs; these take 3-6 µs. The bytes are exactly those
rmw_fastrtps_cpp produces (tests compare them with what a raw subscription receives from an rclpy
publisher, and read them back with rclpy, rosbags and mcap_ros2), so any ROS 2 subscriber can read
them. rosbags' serializer (``Typestore.serialize_cdr`` / ``deserialize_cdr``, which writes the same
bytes) is slower: ``bench/bench_cdr.py`` measured ours 2.3-2.4x faster encoding and 1.5-6x faster
decoding JointState (13 names) and PoseStamped, and rclpy 4-6x slower than ours in the same run.
Layout: a 4-byte encapsulation header ``00 01 00 00`` (CDR, little endian), then the fields in
order, each primitive aligned to its size relative to the end of the header; strings are a uint32
length (including the NUL), the bytes and a NUL; sequences a uint32 count and the elements.
"""
from __future__ import annotations

import struct
import threading
from collections.abc import Iterable

import numpy as np
from numpy.typing import NDArray

from jaw_tasks.core.errors import TaskError

Array = NDArray[np.float64]

CDR_LE_HEADER = b'\x00\x01\x00\x00'
_U32 = struct.Struct('<I')
_TIME = struct.Struct('<iI')
_PADDING = (b'', b'\0', b'\0\0', b'\0\0\0')


class CdrError(TaskError):
    """Bytes that are not the expected little-endian CDR message."""


class CdrWriter:
    """Append fields to a CDR buffer; :meth:`bytes` returns the message."""

    __slots__ = ('_buf',)

    def __init__(self, start: bytes = CDR_LE_HEADER) -> None:
        """Start a message (``start``: the encapsulation header, or e.g. a packed :class:`FixedLayout`)."""
        self._buf = bytearray(start)

    def _align(self, size: int) -> None:
        pad = -(len(self._buf) - 4) % size
        if pad:
            self._buf += b'\0' * pad

    def time(self, t_ns: int) -> None:
        """``builtin_interfaces/Time`` of ``t_ns`` (int32 sec, uint32 nanosec)."""
        self._align(4)
        self._buf += _TIME.pack(*divmod(t_ns, 1_000_000_000))

    def octet(self, value: int) -> None:
        """One ``byte``/``uint8``."""
        self._buf.append(value)

    def uint32(self, value: int) -> None:
        """One ``uint32``."""
        self._align(4)
        self._buf += _U32.pack(value)

    def int32s(self, *values: int) -> None:
        """Consecutive ``int32`` fields."""
        self._align(4)
        self._buf += struct.pack(f'<{len(values)}i', *values)

    def floats(self, values: Array | list[float] | tuple[float, ...]) -> None:
        """Consecutive ``float32`` fields (e.g. a ``std_msgs/ColorRGBA``, or the elements of a sequence)."""
        arr = np.asarray(values, dtype='<f4')
        if arr.size:
            self._align(4)
            self._buf += arr.tobytes()

    def octets(self, data: bytes) -> None:
        """A ``uint8[]`` sequence."""
        self.uint32(len(data))
        self._buf += data

    def string(self, text: str) -> None:
        """One ``string``."""
        self.texts((text,))

    def texts(self, texts: Iterable[str]) -> None:
        """Consecutive ``string`` fields (one call for many: the hot path of diagnostics)."""
        buf, pack = self._buf, _U32.pack
        for text in texts:
            data = text.encode('utf-8')
            buf += _PADDING[-len(buf) % 4]  # the header is 4 bytes: 4-alignment is absolute
            buf += pack(len(data) + 1)
            buf += data
            buf.append(0)

    def strings(self, texts: tuple[str, ...] | list[str]) -> None:
        """A ``string[]`` sequence."""
        self.uint32(len(texts))
        self.texts(texts)

    def doubles(self, values: Array | list[float] | tuple[float, ...], *, sequence: bool = True) -> None:
        """A ``float64[]`` sequence (``sequence=False``: a fixed-size ``float64[n]`` array).

        A 2-D array is a sequence of ``len(values)`` structs of ``values.shape[1]`` doubles each
        (e.g. ``geometry_msgs/Point[]``).
        """
        arr = np.asarray(values, dtype='<f8')
        if sequence:
            self.uint32(len(arr))
        if arr.size:
            self._align(8)
            self._buf += arr.tobytes()

    def zeros(self, n_doubles: int) -> None:
        """A fixed-size ``float64[n]`` array of zeros (covariances)."""
        self._align(8)
        self._buf += bytes(8 * n_doubles)

    def bytes(self) -> bytes:
        """The encoded message."""
        return bytes(self._buf)

    def time_slot(self) -> int:
        """Reserve a ``builtin_interfaces/Time``; returns its byte offset (for :class:`FixedLayout`)."""
        self._align(4)
        self._buf += bytes(8)
        return len(self._buf) - 8

    def doubles_slot(self, n: int, *, sequence: bool = True) -> int:
        """Reserve ``n`` doubles (a sequence of ``n``, or a fixed array); returns their byte offset."""
        if sequence:
            self.uint32(n)
        if n:  # an empty sequence has no alignment padding
            self._align(8)
            self._buf += bytes(8 * n)
        return len(self._buf) - 8 * n

    def layout(self, time_offset: int, double_slots: list[tuple[int, int]]) -> FixedLayout:
        """A :class:`FixedLayout` of this buffer with its time slot and ``(offset, n)`` double slots."""
        return FixedLayout(bytes(self._buf), time_offset, double_slots)


class FixedLayout:
    """A message whose strings and sizes never change: encoded and decoded by ``struct`` at offsets.

    Built once per message shape (e.g. a JointState with given names) from a :class:`CdrWriter`
    template; :meth:`pack` writes the stamp and the doubles into a copy of the template (~2 µs),
    :meth:`unpack` reads them back from bytes of the same shape (None if the shape differs, e.g. another
    frame id or other names: decode those with :class:`CdrReader`).
    """

    def __init__(self, template: bytes, time_offset: int, double_slots: list[tuple[int, int]]) -> None:
        self.template, self.time_offset = template, time_offset
        self._slots = [(offset, struct.Struct(f'<{n}d')) for offset, n in double_slots]
        marks = sorted([(time_offset, 8)] + [(o, 8 * n) for o, n in double_slots])
        edges = [0, *(x for o, size in marks for x in (o, o + size)), len(template)]
        self._constant = [(a, template[a:b]) for a, b in zip(edges[::2], edges[1::2]) if b > a]

    def pack(self, t_ns: int, *arrays: Array | list[float] | tuple[float, ...]) -> bytes:
        """The message with stamp ``t_ns`` and one array of doubles per slot."""
        buf = bytearray(self.template)
        _TIME.pack_into(buf, self.time_offset, *divmod(t_ns, 1_000_000_000))
        for (offset, fmt), values in zip(self._slots, arrays):
            fmt.pack_into(buf, offset, *(values.tolist() if isinstance(values, np.ndarray) else values))
        return bytes(buf)

    def unpack(self, data: bytes) -> tuple[int, list[tuple[float, ...]]] | None:
        """Stamp (ns) and the doubles of each slot, or None if ``data`` has another shape."""
        if not self.matches(data):
            return None
        sec, nanosec = _TIME.unpack_from(data, self.time_offset)
        return sec * 1_000_000_000 + nanosec, [fmt.unpack_from(data, offset) for offset, fmt in self._slots]

    def matches(self, data: bytes) -> bool:
        """Whether ``data`` has this layout's shape (length and constant parts: strings, sizes, padding)."""
        if not isinstance(data, (bytes, bytearray)):
            data = bytes(data)  # e.g. a memoryview
        if len(data) != len(self.template):
            return False
        for start, part in self._constant:
            if not data.startswith(part, start):  # compares in place, without copying a slice
                return False
        return True

    def stamp_ns(self, data: bytes) -> int:
        """The stamp (ns) of a message that :meth:`matches` this layout."""
        sec, nanosec = _TIME.unpack_from(data, self.time_offset)
        return sec * 1_000_000_000 + nanosec

    def slot_offset(self, slot: int) -> int:
        """Byte offset of slot ``slot``'s first double."""
        return self._slots[slot][0]

    def slot_array(self, data: bytes, slot: int) -> Array:
        """The doubles of slot ``slot`` of a message that :meth:`matches` this layout, as a new array."""
        offset, fmt = self._slots[slot]
        return np.frombuffer(data, dtype='<f8', count=fmt.size // 8, offset=offset).copy()


class FixedMessage:
    """A preallocated message of a :class:`FixedLayout`: constant slots written once, the others per message.

    The per-step encoders (:mod:`jaw_tasks.wire.messages`) hold one per message shape: :meth:`pack`
    writes the stamp and the varying slots into the message's own buffer with ``struct.pack_into`` and
    returns a copy of it, instead of copying the template and writing every slot (the NaN slots of
    a JointState too). Measured in one run (loaded machine): an activations JointState of 13
    muscles 2.6 µs against 8.9 µs. Calls from several threads are serialised by a lock.

    Parameters
    ----------
    layout : FixedLayout
        The message's shape.
    constant : mapping of slot index to values
        Slots that hold the same doubles in every message (e.g. NaN), written now.
    """

    def __init__(self, layout: FixedLayout, constant: dict[int, Array | list[float] | tuple[float, ...]]) -> None:
        self.layout = layout
        self._buf = bytearray(layout.template)
        for index, values in constant.items():
            offset, fmt = layout._slots[index]
            fmt.pack_into(self._buf, offset, *values)
        self._varying = [slot for index, slot in enumerate(layout._slots) if index not in constant]
        self._lock = threading.Lock()

    def pack(self, t_ns: int, *arrays: Array | list[float] | tuple[float, ...]) -> bytes:
        """The message with stamp ``t_ns`` and one array of doubles per varying slot (in slot order)."""
        buf = self._buf
        with self._lock:
            _TIME.pack_into(buf, self.layout.time_offset, *divmod(t_ns, 1_000_000_000))
            for (offset, fmt), values in zip(self._varying, arrays):
                fmt.pack_into(buf, offset, *(values.tolist() if isinstance(values, np.ndarray) else values))
            return bytes(buf)


class CdrReader:
    """Read fields in order from a CDR message (raises :class:`CdrError` on malformed bytes)."""

    __slots__ = ('_data', '_pos')

    def __init__(self, data: bytes) -> None:
        if len(data) < 4 or data[1] != 1:
            raise CdrError(f'not a little-endian CDR message (header {bytes(data[:4])!r})')
        self._data, self._pos = data, 4

    def _align(self, size: int) -> None:
        self._pos += -(self._pos - 4) % size

    def _need(self, n: int) -> None:
        if self._pos + n > len(self._data):
            raise CdrError(f'message ends at byte {len(self._data)}; {n} more bytes expected at {self._pos}')

    def time(self) -> int:
        """``builtin_interfaces/Time`` as integer ns."""
        self._align(4)
        self._need(8)
        sec, nanosec = _TIME.unpack_from(self._data, self._pos)
        self._pos += 8
        return sec * 1_000_000_000 + nanosec

    def octet(self) -> int:
        """One ``byte``/``uint8``."""
        self._need(1)
        self._pos += 1
        return self._data[self._pos - 1]

    def uint32(self) -> int:
        """One ``uint32``."""
        self._align(4)
        self._need(4)
        (value,) = _U32.unpack_from(self._data, self._pos)
        self._pos += 4
        return int(value)

    def string(self) -> str:
        """One ``string``."""
        n = self.uint32()
        self._need(n)
        try:
            text = bytes(self._data[self._pos:self._pos + max(n - 1, 0)]).decode('utf-8')
        except UnicodeDecodeError as err:
            raise CdrError(f'string at byte {self._pos} is not UTF-8: {err.reason}') from None
        self._pos += n
        return text

    def strings(self) -> list[str]:
        """A ``string[]`` sequence."""
        return [self.string() for _ in range(self.uint32())]

    def doubles(self, n: int | None = None) -> Array:
        """A ``float64[]`` sequence, or a fixed ``float64[n]`` array when ``n`` is given (a copy)."""
        if n is None:
            n = self.uint32()
        if n == 0:
            return np.zeros(0)
        self._align(8)
        self._need(8 * n)
        arr = np.frombuffer(self._data, dtype='<f8', count=n, offset=self._pos).copy()
        self._pos += 8 * n
        return arr

    def skip_doubles(self, n: int) -> None:
        """Skip a fixed ``float64[n]`` array."""
        self._align(8)
        self._need(8 * n)
        self._pos += 8 * n
