"""CDR encoding of ``visualization_msgs/MarkerArray`` (Jazzy's Marker), for the per-frame markers.

rclpy converts a message field by field from Python objects: the jaw fragment's 4,500 mesh
corners cost ~7 ms per ``/jaw/markers`` message that way. :func:`marker_array_cdr` takes the
constant point lists as numpy arrays (one copy into the buffer) and every other field from the
rclpy :class:`~visualization_msgs.msg.Marker` objects, and writes the bytes rmw_fastrtps_cpp
writes for the same message (tested against a raw subscription).
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import NDArray
from visualization_msgs.msg import Marker

from jaw_tasks.wire.cdr import CdrWriter

Array = NDArray[np.float64]


def marker_array_cdr(markers: Sequence[Marker], points_m: Mapping[int, Array] | None = None) -> bytes:
    """The CDR bytes of ``MarkerArray(markers=markers)``.

    Parameters
    ----------
    markers : sequence of Marker
        The markers, in order.
    points_m : mapping of int to array, shape (n, 3), optional
        Points (m) that replace ``markers[i].points`` for the indices ``i`` given (the marker's own
        ``points`` are then ignored).

    Returns
    -------
    bytes
        Little-endian CDR with the encapsulation header, ready for ``Publisher.publish``.
    """
    w = CdrWriter()
    w.uint32(len(markers))
    for i, marker in enumerate(markers):
        _marker(w, marker, None if points_m is None else points_m.get(i))
    return w.bytes()


def _marker(w: CdrWriter, marker: Marker, points_m: Array | None) -> None:
    """Append one Marker (fields in the order of Jazzy's ``visualization_msgs/msg/Marker``)."""
    _header(w, marker.header)
    w.string(marker.ns)
    w.int32s(marker.id, marker.type, marker.action)
    pose = marker.pose
    w.doubles([pose.position.x, pose.position.y, pose.position.z, pose.orientation.x, pose.orientation.y,
               pose.orientation.z, pose.orientation.w, marker.scale.x, marker.scale.y, marker.scale.z],
              sequence=False)
    _colors(w, [marker.color], sequence=False)
    w.int32s(marker.lifetime.sec)
    w.uint32(marker.lifetime.nanosec)
    w.octet(int(marker.frame_locked))
    points = points_m if points_m is not None else [(p.x, p.y, p.z) for p in marker.points]
    w.doubles(np.asarray(points, dtype=np.float64).reshape(-1, 3))
    _colors(w, marker.colors)
    w.string(marker.texture_resource)
    texture = marker.texture
    _header(w, texture.header)
    w.string(texture.format)
    w.octets(bytes(texture.data))
    w.uint32(len(marker.uv_coordinates))
    w.floats([x for uv in marker.uv_coordinates for x in (uv.u, uv.v)])
    w.string(marker.text)
    w.string(marker.mesh_resource)
    w.string(marker.mesh_file.filename)
    w.octets(bytes(marker.mesh_file.data))
    w.octet(int(marker.mesh_use_embedded_materials))


def _header(w: CdrWriter, header: object) -> None:
    """Append a ``std_msgs/Header``."""
    stamp = header.stamp  # type: ignore[attr-defined]
    w.time(stamp.sec * 1_000_000_000 + stamp.nanosec)
    w.string(header.frame_id)  # type: ignore[attr-defined]


def _colors(w: CdrWriter, colors: Sequence[object], *, sequence: bool = True) -> None:
    """Append ``std_msgs/ColorRGBA`` values: a sequence, or one fixed field (``sequence=False``)."""
    if sequence:
        w.uint32(len(colors))
    w.floats([x for c in colors for x in (c.r, c.g, c.b, c.a)])  # type: ignore[attr-defined]
