"""A tracking recording in SI units: sample times, marker positions and/or rigid-body poses.

Every reader of :mod:`jaw_tasks.io` returns a :class:`TrackingRecording` and every writer takes
one; file units are converted at the edge (lengths to m, angles to rad), so the arrays here are SI.
A frame without a measurement is NaN (an occluded marker, a dropped pose), never a guess.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from jaw_tasks.core.errors import TaskError

Array = NDArray[np.float64]

#: File length units and their size in metres.
LENGTH_UNITS_M = {'m': 1.0, 'cm': 1e-2, 'mm': 1e-3}
#: File angle units and their size in radians.
ANGLE_UNITS_RAD = {'rad': 1.0, 'deg': np.pi / 180.0}
#: Body points a pose's positions may refer to (names of :attr:`jaw_sim.model.JawModel.point_names`).
POSE_POINTS = ('body_origin', 'lower_incisor', 'right_condyle', 'left_condyle')
#: Longest gap between two samples with a pose that a replay bridges by default, s (:mod:`jaw_tasks.io.source`).
DEFAULT_MAX_GAP_S = 0.25
#: Posture held in a static trial, and from which displacements are read, by default.
DEFAULT_REFERENCE_POSTURE = 'IP'


class TrackingFileError(TaskError):
    """A tracking file cannot be read or written; the message names the file and what is missing."""


def length_scale_m(unit: str, where: str) -> float:
    """Size of the length unit ``unit`` in metres; raises naming ``where`` and the known units."""
    try:
        return LENGTH_UNITS_M[unit.strip().lower()]
    except KeyError:
        raise TrackingFileError(f'{where}: unknown length unit {unit!r}; '
                                f'known units are {list(LENGTH_UNITS_M)}') from None


def angle_scale_rad(unit: str, where: str) -> float:
    """Size of the angle unit ``unit`` in radians; raises naming ``where`` and the known units."""
    try:
        return ANGLE_UNITS_RAD[unit.strip().lower()]
    except KeyError:
        raise TrackingFileError(f'{where}: unknown angle unit {unit!r}; '
                                f'known units are {list(ANGLE_UNITS_RAD)}') from None


@dataclass(frozen=True)
class TrackingRecording:
    """Samples of a jaw tracker, SI units.

    Parameters
    ----------
    times_s : (n,)
        Sample times, s, strictly increasing.
    frame : str
        Frame the positions and orientations are expressed in: ``'skull'`` (the model's world
        frame) or a tracker frame name such as ``'tracker'`` (needs a registration,
        :mod:`jaw_tasks.core.tracking`).
    marker_names : tuple of str
        Names of the markers (empty for a pose-only recording).
    markers_m : (n, k, 3)
        Marker positions, m; NaN where a marker was not seen.
    R : (n, 3, 3), optional
        Rigid-body orientation per sample (``x_frame = R x_body + p``); NaN rows are dropouts.
    p_m : (n, 3), optional
        Position of the body point ``point`` per sample, m; NaN rows are dropouts.
    point : str
        Which body point ``p_m`` refers to (one of :data:`POSE_POINTS`).
    marker_body_m : (k, 3), optional
        Each marker's position in the jaw body frame, m, when the file says (jaw_lab's own files).
    source : str
        Where the data came from (file name), for messages.
    """

    times_s: Array
    frame: str = 'skull'
    marker_names: tuple[str, ...] = ()
    markers_m: Array = field(default_factory=lambda: np.zeros((0, 0, 3)))
    R: Array | None = None
    p_m: Array | None = None
    point: str = 'body_origin'
    marker_body_m: Array | None = None
    source: str = '<memory>'

    def __post_init__(self) -> None:
        t = np.asarray(self.times_s, dtype=float)
        object.__setattr__(self, 'times_s', t)
        n = len(t)
        where = self.source
        if t.ndim != 1 or n == 0:
            raise TrackingFileError(f'{where}: times_s must be a non-empty 1-D array, got shape {t.shape}')
        if not np.isfinite(t).all():
            raise TrackingFileError(f'{where}: time column has non-finite values at rows '
                                    f'{np.flatnonzero(~np.isfinite(t))[:5].tolist()}')
        if n > 1 and not (np.diff(t) > 0).all():
            raise TrackingFileError(f'{where}: times must increase strictly; row {int(np.argmin(np.diff(t) > 0)) + 1} '
                                    f'does not')
        markers = np.asarray(self.markers_m, dtype=float)
        if not self.marker_names:
            markers = np.zeros((n, 0, 3))
        if markers.shape != (n, len(self.marker_names), 3):
            raise TrackingFileError(f'{where}: markers_m must have shape {(n, len(self.marker_names), 3)}, '
                                    f'got {markers.shape}')
        object.__setattr__(self, 'markers_m', markers)
        if (self.R is None) != (self.p_m is None):
            raise TrackingFileError(f'{where}: a pose needs both R and p_m')
        if self.R is not None:
            R, p = np.asarray(self.R, dtype=float), np.asarray(self.p_m, dtype=float)
            if R.shape != (n, 3, 3) or p.shape != (n, 3):
                raise TrackingFileError(f'{where}: pose arrays must be (n, 3, 3) and (n, 3), got {R.shape}, {p.shape}')
            object.__setattr__(self, 'R', R)
            object.__setattr__(self, 'p_m', p)
        elif not self.marker_names:
            raise TrackingFileError(f'{where}: no markers and no pose; nothing to track')
        if self.marker_body_m is not None:
            body = np.asarray(self.marker_body_m, dtype=float)
            if body.shape != (len(self.marker_names), 3):
                raise TrackingFileError(f'{where}: marker_body_m must have shape {(len(self.marker_names), 3)}, '
                                        f'got {body.shape}')
            object.__setattr__(self, 'marker_body_m', body)
        if self.point not in POSE_POINTS:
            raise TrackingFileError(f'{where}: point {self.point!r} unknown; '
                                    f'positions may refer to {list(POSE_POINTS)}')

    @property
    def n(self) -> int:
        """Number of samples."""
        return len(self.times_s)

    @property
    def has_pose(self) -> bool:
        """True if the recording carries rigid-body poses."""
        return self.R is not None

    @property
    def rate_hz(self) -> float:
        """Median sample rate, Hz (0 for a single sample)."""
        return float(1.0 / np.median(np.diff(self.times_s))) if self.n > 1 else 0.0

    def pose_valid(self) -> NDArray[np.bool_]:
        """Per sample: the pose is measured (no NaN)."""
        if self.R is None or self.p_m is None:
            raise TrackingFileError(f'{self.source}: the recording has no poses (markers only)')
        return np.asarray(np.isfinite(self.R).all(axis=(1, 2)) & np.isfinite(self.p_m).all(axis=1), dtype=np.bool_)

    def marker(self, name: str) -> Array:
        """Positions of marker ``name`` (n, 3), m."""
        try:
            return self.markers_m[:, self.marker_names.index(name)]
        except ValueError:
            raise TrackingFileError(f'{self.source}: no marker {name!r}; '
                                    f'the file has {list(self.marker_names)}') from None
