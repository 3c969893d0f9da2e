"""``visualization_msgs/MarkerArray`` content for the Foxglove 3D panel (and RViz), without TF.

Everything is expressed in the single frame ``skull`` (the world frame of the model, metres):

* the fixed skull meshes (maxilla, cranium, hyoid) are TRIANGLE_LIST markers with identity
  pose, published once (:meth:`MarkerBuilder.static_markers`, use a transient-local publisher);
* the jaw fragment is a TRIANGLE_LIST whose points are the body coordinates of a decimated
  ``postcan`` mesh and whose ``pose`` is the jaw pose (R, p), so per frame only the pose
  changes (:meth:`MarkerBuilder.dynamic_markers`);
* the muscles are one LINE_LIST (two points per muscle) coloured per vertex by activation,
  light grey at 0 to red at 1;
* a target is a SPHERE (target point) and/or an axes triad (LINE_LIST with the target pose);
* the bite force is an ARROW from the bite point along the force direction, length
  ``bite_scale_m_per_N`` × force (default 1 mm per N).

Meshes carry a single ``color`` and no per-vertex colours: Foxglove and RViz shade
TRIANGLE_LIST markers themselves (normals computed from the triangles), and leaving
``colors`` empty halves the message size.
"""
from __future__ import annotations

import copy
from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Pose, Quaternion, Vector3
from numpy.typing import ArrayLike, NDArray
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from jaw_sim.meshes import TriangleMesh, load_model_mesh
from jaw_sim.model import JawModel
from jaw_sim.rotations import quaternion_xyzw
from jaw_sim.simulator import StepRecord
from jaw_tasks.ros.marker_cdr import marker_array_cdr

Array = NDArray[np.float64]

FRAME_ID = 'skull'
SKULL_MESH_NAMES = ('maxilla', 'cranium_t', 'hyoid_t')
FRAGMENT_MESH_NAME = 'postcan'
SKULL_MAX_TRIANGLES = 2000  # 3 meshes: the static MarkerArray stays below 512 kB (see the test)
FRAGMENT_MAX_TRIANGLES = 3000
BITE_SCALE_M_PER_N = 1e-3

SKULL_RGBA = (0.86, 0.86, 0.84, 1.0)
FRAGMENT_RGBA = (0.93, 0.82, 0.62, 1.0)
MUSCLE_REST_RGBA = (0.85, 0.85, 0.85, 1.0)
MUSCLE_ACTIVE_RGBA = (1.0, 0.0, 0.0, 1.0)
TARGET_RGBA = (0.1, 0.8, 0.2, 0.8)
BITE_RGBA = (1.0, 0.55, 0.0, 1.0)
AXES_RGBA = ((1.0, 0.0, 0.0, 1.0), (0.0, 0.8, 0.0, 1.0), (0.0, 0.3, 1.0, 1.0))

MUSCLE_LINE_WIDTH_M = 1.5e-3
TARGET_SPHERE_DIAMETER_M = 3e-3
TARGET_AXES_LENGTH_M = 10e-3
TARGET_AXES_LINE_WIDTH_M = 0.8e-3
BITE_SHAFT_DIAMETER_M = 1.5e-3
BITE_HEAD_DIAMETER_M = 3.5e-3
BITE_HEAD_LENGTH_M = 3.5e-3
ACTIVATION_COLOR_LEVELS = 256

NS_SKULL = 'skull'
NS_FRAGMENT = 'fragment'
NS_MUSCLES = 'muscles'
NS_TARGET = 'target'
NS_BITE = 'bite_force'
TARGET_POINT_ID = 0
TARGET_POSE_ID = 1

TargetPose = tuple[ArrayLike, ArrayLike]


class MarkerBuilder:
    """Build the static (skull) and dynamic (jaw, muscles, target, bite) markers.

    All geometry that does not change (mesh point lists, colours, scales) is built once here;
    :meth:`dynamic_markers` only fills in stamps, poses and the muscle lines. Returned messages
    share these precomputed point lists: treat them as read-only.

    Parameters
    ----------
    muscle_names : sequence of str
        Names of the muscles, in the order of the ``muscle_endpoints_m`` and ``activations``
        arrays passed to :meth:`dynamic_markers`.
    skull_meshes : mapping of str to TriangleMesh, optional
        Fixed meshes in world coordinates (m), drawn with identity pose. Default: the model's
        maxilla, cranium and hyoid, each decimated to ``SKULL_MAX_TRIANGLES``.
    fragment_mesh : TriangleMesh, optional
        The jaw fragment in body coordinates (m). Default: ``postcan`` decimated to
        ``FRAGMENT_MAX_TRIANGLES``. Meshes passed in are used as given (not decimated).
    target_axes_origin_m : array_like, shape (3,), optional
        Body point (m) at which the target-pose triad is drawn (e.g. the lower incisor);
        default the body origin.
    bite_scale_m_per_N : float
        Bite-force arrow length per newton (m/N); default 1 mm per N.
    frame_id : str
        Frame of every marker.
    """

    def __init__(self, muscle_names: Sequence[str], *,
                 skull_meshes: Mapping[str, TriangleMesh] | None = None,
                 fragment_mesh: TriangleMesh | None = None,
                 target_axes_origin_m: ArrayLike | None = None,
                 bite_scale_m_per_N: float = BITE_SCALE_M_PER_N,
                 frame_id: str = FRAME_ID) -> None:
        if skull_meshes is None:
            skull_meshes = {name: load_model_mesh(name, SKULL_MAX_TRIANGLES) for name in SKULL_MESH_NAMES}
        if fragment_mesh is None:
            fragment_mesh = load_model_mesh(FRAGMENT_MESH_NAME, FRAGMENT_MAX_TRIANGLES)
        if not (np.isfinite(bite_scale_m_per_N) and bite_scale_m_per_N > 0):
            raise ValueError(f'bite_scale_m_per_N must be positive, got {bite_scale_m_per_N}')
        self.muscle_names = tuple(muscle_names)
        self.frame_id = frame_id
        self.bite_scale_m_per_N = float(bite_scale_m_per_N)
        self.skull_meshes = MappingProxyType(dict(skull_meshes))
        self.fragment_mesh = fragment_mesh
        origin_m = (np.zeros(3) if target_axes_origin_m is None
                    else _vector3(target_axes_origin_m, 'target_axes_origin_m'))
        self._skull = [_mesh_marker(mesh, NS_SKULL, i, SKULL_RGBA)
                       for i, mesh in enumerate(self.skull_meshes.values())]
        self._fragment = _mesh_marker(fragment_mesh, NS_FRAGMENT, 0, FRAGMENT_RGBA)
        self._fragment_corners_m = np.ascontiguousarray(fragment_mesh.triangle_corners_m().reshape(-1, 3),
                                                        dtype=np.float64)
        self._muscles = _template(NS_MUSCLES, 0, Marker.LINE_LIST, (MUSCLE_LINE_WIDTH_M, 0.0, 0.0),
                                  MUSCLE_REST_RGBA)
        self._target_point = _template(NS_TARGET, TARGET_POINT_ID, Marker.SPHERE,
                                       (TARGET_SPHERE_DIAMETER_M,) * 3, TARGET_RGBA)
        self._target_pose = _axes_marker(origin_m)
        self._bite = _template(NS_BITE, 0, Marker.ARROW,
                               (BITE_SHAFT_DIAMETER_M, BITE_HEAD_DIAMETER_M, BITE_HEAD_LENGTH_M), BITE_RGBA)
        self._activation_colors = [_color(rgba) for rgba in _activation_rgba(ACTIVATION_COLOR_LEVELS)]

    def static_markers(self, stamp: Time) -> MarkerArray:
        """Return the fixed skull meshes (publish once, transient local)."""
        header = self._header(stamp)
        return MarkerArray(markers=[_stamped(m, header) for m in self._skull])

    def dynamic_markers(self, stamp: Time, R: ArrayLike, p: ArrayLike,
                        muscle_endpoints_m: ArrayLike, activations: ArrayLike, *,
                        target_point_m: ArrayLike | None = None,
                        target_pose: TargetPose | None = None,
                        bite_point_m: ArrayLike | None = None,
                        bite_direction: ArrayLike | None = None,
                        bite_force_N: float | None = None) -> MarkerArray:
        """Return the per-frame markers.

        Parameters
        ----------
        stamp : builtin_interfaces.msg.Time
            Header stamp of every marker.
        R, p : array_like
            Jaw pose, ``x_world = R x_body + p`` (3×3, and 3-vector in m).
        muscle_endpoints_m : array_like, shape (n_muscles, 2, 3)
            World positions (m) of both ends of each muscle.
        activations : array_like, shape (n_muscles,)
            Muscle activations; clipped to [0, 1] for colouring.
        target_point_m : array_like, shape (3,), optional
            Target point in world coordinates (m), drawn as a sphere.
        target_pose : (R, p), optional
            Target jaw pose, drawn as an axes triad at ``target_axes_origin_m`` moved by it.
        bite_point_m, bite_direction : array_like, shape (3,), optional
            Tail of the bite-force arrow (m) and its direction (normalised here).
        bite_force_N : float, optional
            Bite force (N); the arrow length is ``bite_scale_m_per_N × bite_force_N`` (a negative
            force reverses the arrow).

        Returns
        -------
        MarkerArray
            fragment, muscles, target point, target pose, bite force — in this order. Items
            that are not given (or a zero bite force) are sent as DELETE, so a stale marker
            from an earlier frame disappears.
        """
        return MarkerArray(markers=self._dynamic(stamp, R, p, muscle_endpoints_m, activations, target_point_m,
                                                 target_pose, bite_point_m, bite_direction, bite_force_N))

    def dynamic_markers_cdr(self, stamp: Time, R: ArrayLike, p: ArrayLike,
                            muscle_endpoints_m: ArrayLike, activations: ArrayLike, *,
                            target_point_m: ArrayLike | None = None,
                            target_pose: TargetPose | None = None,
                            bite_point_m: ArrayLike | None = None,
                            bite_direction: ArrayLike | None = None,
                            bite_force_N: float | None = None) -> bytes:
        """:meth:`dynamic_markers` as CDR bytes (same arguments), ~50x cheaper than rclpy's conversion.

        Returns
        -------
        bytes
            The serialized MarkerArray, ready for ``Publisher.publish``.
        """
        markers = self._dynamic(stamp, R, p, muscle_endpoints_m, activations, target_point_m, target_pose,
                                bite_point_m, bite_direction, bite_force_N)
        return marker_array_cdr(markers, {0: self._fragment_corners_m})

    def _dynamic(self, stamp: Time, R: ArrayLike, p: ArrayLike, muscle_endpoints_m: ArrayLike,
                 activations: ArrayLike, target_point_m: ArrayLike | None, target_pose: TargetPose | None,
                 bite_point_m: ArrayLike | None, bite_direction: ArrayLike | None,
                 bite_force_N: float | None) -> list[Marker]:
        header = self._header(stamp)
        return [
            _posed(self._fragment, header, R, p),
            self._muscle_lines(header, muscle_endpoints_m, activations),
            self._target_point_marker(header, target_point_m),
            self._target_pose_marker(header, target_pose),
            self._bite_marker(header, bite_point_m, bite_direction, bite_force_N),
        ]

    def _header(self, stamp: Time) -> Header:
        """Return a header in this builder's frame."""
        return Header(stamp=stamp, frame_id=self.frame_id)

    def _muscle_lines(self, header: Header, endpoints_m: ArrayLike, activations: ArrayLike) -> Marker:
        """Return the LINE_LIST of all muscles, two points and two colours per muscle."""
        n = len(self.muscle_names)
        ends = np.asarray(endpoints_m, dtype=np.float64)
        act = np.asarray(activations, dtype=np.float64)
        if ends.shape != (n, 2, 3) or act.shape != (n,):
            raise ValueError(f'expected muscle_endpoints_m ({n}, 2, 3) and activations ({n},), '
                             f'got {ends.shape} and {act.shape}')
        if not (np.isfinite(ends).all() and np.isfinite(act).all()):
            raise ValueError('muscle endpoints and activations must be finite')
        levels = np.rint(np.clip(act, 0.0, 1.0) * (ACTIVATION_COLOR_LEVELS - 1)).astype(np.intp)
        marker = _stamped(self._muscles, header)
        marker.points = [Point(x=x, y=y, z=z) for x, y, z in ends.reshape(-1, 3).tolist()]
        marker.colors = [self._activation_colors[k] for k in np.repeat(levels, 2).tolist()]
        return marker

    def _target_point_marker(self, header: Header, target_point_m: ArrayLike | None) -> Marker:
        """Return the target sphere, or its DELETE if there is no target point."""
        if target_point_m is None:
            return _deleted(self._target_point, header)
        return _posed(self._target_point, header, np.eye(3), _vector3(target_point_m, 'target_point_m'))

    def _target_pose_marker(self, header: Header, target_pose: TargetPose | None) -> Marker:
        """Return the target axes triad, or its DELETE if there is no target pose."""
        if target_pose is None:
            return _deleted(self._target_pose, header)
        R, p = target_pose
        return _posed(self._target_pose, header, R, p)

    def _bite_marker(self, header: Header, point_m: ArrayLike | None, direction: ArrayLike | None,
                     force_N: float | None) -> Marker:
        """Return the bite-force arrow, or its DELETE if any input is missing or the force is 0."""
        if point_m is None or direction is None or force_N is None or force_N == 0.0:
            return _deleted(self._bite, header)
        tail = _vector3(point_m, 'bite_point_m')
        d = _vector3(direction, 'bite_direction')
        norm = float(np.linalg.norm(d))
        if norm == 0.0 or not np.isfinite(force_N):
            raise ValueError(f'bite_direction must be non-zero and bite_force_N finite, got {d}, {force_N}')
        head = tail + (self.bite_scale_m_per_N * float(force_N) / norm) * d
        marker = _stamped(self._bite, header)
        marker.points = [_point(tail), _point(head)]
        return marker


# --------------------------------------------------------------------------- helpers

def _color(rgba: Sequence[float]) -> ColorRGBA:
    """Return a ColorRGBA from an (r, g, b, a) tuple, rounded to float32 as it is sent."""
    r, g, b, a = np.asarray(rgba, dtype=np.float32).tolist()
    return ColorRGBA(r=r, g=g, b=b, a=a)


def _activation_rgba(levels: int) -> Array:
    """Return ``levels`` colours from MUSCLE_REST_RGBA (activation 0) to MUSCLE_ACTIVE_RGBA (1)."""
    s = np.linspace(0.0, 1.0, levels)[:, None]
    return (1.0 - s) * np.asarray(MUSCLE_REST_RGBA) + s * np.asarray(MUSCLE_ACTIVE_RGBA)


def _point(xyz: Array) -> Point:
    """Return a Point from a 3-vector."""
    x, y, z = xyz.tolist()
    return Point(x=x, y=y, z=z)


def _vector3(value: ArrayLike, name: str) -> Array:
    """Return ``value`` as a finite float 3-vector, or raise ValueError naming it."""
    v = np.asarray(value, dtype=np.float64)
    if v.shape != (3,) or not np.isfinite(v).all():
        raise ValueError(f'{name} must be a finite 3-vector, got {value!r}')
    return v


def _template(ns: str, marker_id: int, marker_type: int, scale: tuple[float, float, float],
              rgba: Sequence[float]) -> Marker:
    """Return a marker with everything but header, pose and points filled in."""
    sx, sy, sz = scale
    return Marker(ns=ns, id=marker_id, type=marker_type, action=Marker.ADD,
                  scale=Vector3(x=sx, y=sy, z=sz), color=_color(rgba))


def _mesh_marker(mesh: TriangleMesh, ns: str, marker_id: int, rgba: Sequence[float]) -> Marker:
    """Return a TRIANGLE_LIST template with the mesh corners (mesh coordinates) as points."""
    marker = _template(ns, marker_id, Marker.TRIANGLE_LIST, (1.0, 1.0, 1.0), rgba)
    marker.points = [Point(x=x, y=y, z=z) for x, y, z in mesh.triangle_corners_m().reshape(-1, 3).tolist()]
    return marker


def _axes_marker(origin_m: Array) -> Marker:
    """Return the target-pose triad template: three body-frame segments from ``origin_m``."""
    marker = _template(NS_TARGET, TARGET_POSE_ID, Marker.LINE_LIST, (TARGET_AXES_LINE_WIDTH_M, 0.0, 0.0),
                       AXES_RGBA[0])
    tips = origin_m + TARGET_AXES_LENGTH_M * np.eye(3)
    marker.points = [_point(xyz) for tip in tips for xyz in (origin_m, tip)]
    marker.colors = [_color(rgba) for rgba in AXES_RGBA for _ in range(2)]
    return marker


def _stamped(template: Marker, header: Header) -> Marker:
    """Return a shallow copy of ``template`` with ``header`` (point lists stay shared)."""
    marker = copy.copy(template)
    marker.header = header
    return marker


def _posed(template: Marker, header: Header, R: ArrayLike, p: ArrayLike) -> Marker:
    """Return a stamped copy of ``template`` whose pose is (R, p)."""
    R = np.asarray(R, dtype=np.float64)
    if R.shape != (3, 3) or not np.isfinite(R).all():
        raise ValueError(f'R must be a finite 3x3 rotation matrix, got shape {R.shape}')
    x, y, z = _vector3(p, 'p').tolist()
    qx, qy, qz, qw = quaternion_xyzw(R).tolist()
    marker = _stamped(template, header)
    marker.pose = Pose(position=Point(x=x, y=y, z=z), orientation=Quaternion(x=qx, y=qy, z=qz, w=qw))
    return marker


def _deleted(template: Marker, header: Header) -> Marker:
    """Return a DELETE for the marker identified by ``template``'s namespace and id."""
    return Marker(header=header, ns=template.ns, id=template.id, action=Marker.DELETE)


def jaw_markers_cdr(builder: MarkerBuilder, model: JawModel, record: StepRecord, t_ns: int,
                    target_pose: tuple[Array, Array] | None) -> bytes:
    """``/jaw/markers`` of one step.

    Fragment at the jaw pose, muscles coloured by activation, the target pose triad, and the
    bite-force arrow (``RBITE`` force, along the plane normal).
    """
    R, p = record.R, record.p_m
    ends = np.stack([model.line_jaw_point_m @ R.T + p, model.line_fixed_point_m], axis=1)
    bite: dict[str, Any] = {}
    if 'RBITE' in model.constraint_names:
        k = model.constraint_names.index('RBITE')
        plane = model.constraints[k]
        bite = {'bite_point_m': R @ model.body_points_m[plane.point_index] + p, 'bite_direction': plane.normals[0],
                'bite_force_N': float(record.constraint_force_N[k])}
    stamp = Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)
    return builder.dynamic_markers_cdr(stamp, R, p, ends, model.activation_map @ record.activations,
                                       target_pose=target_pose, **bite)
