"""A marker file's registration from files and values: tracker-to-skull transform, marker coordinates, static trial.

What turns a marker recording into jaw poses (:class:`jaw_tasks.core.tracking.Registration`) comes
from the command line or node parameters in one of these forms:

* **tracker-to-skull transform**, ``x_skull = R x_tracker + p`` (the tracker frame's pose in the
  skull frame; translation in **metres**): 7 values ``x, y, z, qx, qy, qz, qw`` (a unit
  quaternion, scalar last), 12 values (the 3x4 matrix ``[R | p]`` row by row) or 16 values (the
  4x4 homogeneous matrix row by row, last row ``0 0 0 1``); given as the values themselves
  (comma- or space-separated) or as a file holding them (plain text, or YAML: a list, a list of
  rows, or a mapping with the key ``tracker_to_skull``). ``R`` must be a rotation to 1e-6.
* **marker coordinates** (:func:`read_marker_coordinates`): a CSV with a header
  ``marker,x_<u>,y_<u>,z_<u>`` (``<u>`` m, cm or mm) and one row per marker, read by any
  spreadsheet; the jaw markers' positions in the jaw body frame (``--marker-body-coordinates``,
  what ``jaw-lab export --trc`` writes beside its file) or head markers' positions in the skull
  frame (``--skull-marker-coordinates``, from which a static trial fits the transform).
* a **static trial**: the recording's first ``static_trial_s`` seconds, held still in a known
  posture (IP by default): :func:`jaw_tasks.core.tracking.register_static_trial` gives the jaw
  markers' body coordinates (and, with head-marker coordinates, the tracker-to-skull transform).
  Every marker not named in the head-marker file is a jaw marker.

:func:`registration_for` combines them for a recording and reports what was used and the RMS
residual of the fit (:class:`RegistrationReport`).
"""
from __future__ import annotations

import csv
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from jaw_sim.rotations import matrix_from_quaternion_xyzw
from jaw_tasks.core.postures import Posture
from jaw_tasks.core.tracking import (
    MIN_MARKERS,
    Registration,
    RigidTransform,
    TrackingError,
    fit_poses,
    register_static_trial,
)
from jaw_tasks.io.recording import LENGTH_UNITS_M, TrackingFileError, TrackingRecording, length_scale_m

#: Largest deviation of ``R^T R`` from the identity accepted in a given transform.
ROTATION_TOLERANCE = 1e-6
#: Value counts of a transform: pose (xyz + quaternion), 3x4 row-major, 4x4 row-major.
TRANSFORM_SIZES = (7, 12, 16)


def transform_from_values(values: Sequence[float] | np.ndarray, name: str = 'tracker_to_skull') -> RigidTransform:
    """7, 12 or 16 numbers (see the module docstring; m) as a transform; raises naming ``name``.

    Raises
    ------
    TrackingFileError
        Another count, a non-finite value, a zero quaternion, a matrix that is not a rotation
        (to :data:`ROTATION_TOLERANCE`, determinant +1), or a 4x4 whose last row is not ``0 0 0 1``.
    """
    v = np.asarray(values, dtype=float).ravel()
    if v.size not in TRANSFORM_SIZES or not np.isfinite(v).all():
        raise TrackingFileError(f'{name}: expected 7 values [x_m, y_m, z_m, qx, qy, qz, qw], 12 (3x4 [R | p_m] row '
                                f'by row) or 16 (4x4 row by row), all finite; got {v.size}: {v.tolist()}')
    if v.size == 7:
        if np.linalg.norm(v[3:]) < 1e-9:
            raise TrackingFileError(f'{name}: the quaternion (values 4-7) is zero')
        return RigidTransform(matrix_from_quaternion_xyzw(v[3:]), v[:3].copy())
    matrix = v.reshape(-1, 4)
    if v.size == 16 and np.abs(matrix[3] - [0.0, 0.0, 0.0, 1.0]).max() > 0:
        raise TrackingFileError(f'{name}: the last row of a 4x4 transform must be 0 0 0 1, got {matrix[3].tolist()}')
    R = matrix[:3, :3]
    off = float(np.abs(R.T @ R - np.eye(3)).max())
    if off > ROTATION_TOLERANCE or np.linalg.det(R) < 0:
        raise TrackingFileError(f'{name}: the 3x3 block is not a rotation (|R^T R - I| = {off:.2e}, allowed '
                                f'{ROTATION_TOLERANCE:g}; det {np.linalg.det(R):+.3f}, must be +1)')
    return RigidTransform(R.copy(), matrix[:3, 3].copy())


def transform_values(transform: RigidTransform) -> list[float]:
    """The 16 values (4x4, row by row; m) of ``transform``, as :func:`transform_from_values` reads them."""
    matrix = np.eye(4)
    matrix[:3, :3], matrix[:3, 3] = transform.R, transform.p_m
    return [float(x) for x in matrix.ravel()]


def read_transform(spec: str, name: str = 'tracker_to_skull') -> RigidTransform:
    """A transform from a file (text or YAML) or from the values in ``spec`` itself (module docstring)."""
    path = Path(spec)
    if path.is_file():
        try:
            content = yaml.safe_load(path.read_text())
        except yaml.YAMLError:
            content = path.read_text()
        if isinstance(content, dict):
            if name not in content:
                raise TrackingFileError(f'{path}: no key {name!r} (it has {sorted(content)})')
            content = content[name]
        where = f'{name} ({path.name})'
    else:
        content, where = spec, name
    if isinstance(content, str):
        content = content.replace(',', ' ').split()
    try:
        values = np.asarray(content, dtype=float).ravel()
    except (TypeError, ValueError):
        raise TrackingFileError(f'{where}: not a file, and not numbers: {str(spec)[:80]!r}') from None
    return transform_from_values(values, where)


def read_marker_coordinates(path: str | Path) -> tuple[tuple[str, ...], np.ndarray]:
    """Marker names and positions (k, 3), m, from a ``marker,x_<u>,y_<u>,z_<u>`` CSV (module docstring).

    Raises
    ------
    TrackingFileError
        No such file, another header, an unknown unit, a row that is not a name and 3 numbers, or a name twice.
    """
    path = Path(path)
    if not path.is_file():
        raise TrackingFileError(f'{path}: no such marker coordinates file')
    rows = [r for r in csv.reader(line for line in path.read_text().splitlines() if not line.startswith('#')) if r]
    header = [c.strip() for c in rows[0]] if rows else []
    unit = header[1].partition('_')[2] if len(header) == 4 else ''
    if header[:1] != ['marker'] or header[1:] != [f'{a}_{unit}' for a in 'xyz'] or unit not in LENGTH_UNITS_M:
        raise TrackingFileError(f'{path.name}: header must be marker,x_<u>,y_<u>,z_<u> with <u> in '
                                f'{list(LENGTH_UNITS_M)}; got {header}')
    scale = length_scale_m(unit, path.name)
    names, positions = [], []
    for number, row in enumerate(rows[1:], start=2):
        try:
            positions.append([float(x) * scale for x in row[1:]])
        except ValueError:
            positions.append([])
        if len(row) != 4 or len(positions[-1]) != 3 or not np.isfinite(positions[-1]).all():
            raise TrackingFileError(f'{path.name}: row {number}: expected a marker name and 3 finite numbers, '
                                    f'got {row}')
        names.append(row[0].strip())
    twice = sorted({n for n in names if names.count(n) > 1})
    if not names or twice:
        raise TrackingFileError(f'{path.name}: ' + (f'marker(s) {twice} listed twice' if twice else 'no markers'))
    return tuple(names), np.array(positions)


def write_marker_coordinates(path: str | Path, names: Sequence[str], positions_m: np.ndarray, *,
                             length_unit: str = 'mm', comment: str = '') -> None:
    """Write marker positions (k, 3), m, as :func:`read_marker_coordinates` reads them (``comment``: a ``#`` line)."""
    scale = length_scale_m(length_unit, 'length_unit')
    with Path(path).open('w', newline='') as f:
        if comment:
            f.write(f'# {comment}\n')
        writer = csv.writer(f)
        writer.writerow(['marker', *(f'{a}_{length_unit}' for a in 'xyz')])
        for name, x in zip(names, np.asarray(positions_m) / scale):
            writer.writerow([name, *(repr(float(v)) for v in x)])


@dataclass(frozen=True)
class RegistrationReport:
    """What a marker recording's registration was made of, and how well it fits.

    Attributes
    ----------
    method : str
        ``'static_trial'``, ``'body_coordinates_file'``, ``'file_body_points'`` (the file carries
        them) or ``'pose'`` (a pose recording, no markers to fit).
    tracker_to_skull : list of float
        The transform used, 16 values (4x4 row by row, m).
    cluster : tuple of str
        The jaw markers fitted.
    frames : int
        Frames the residual is taken over (the static trial's, else every frame with a pose).
    residual_m : float
        RMS distance of the fitted markers from their fit over those frames, m (nan without markers).
    """

    method: str
    tracker_to_skull: list[float]
    cluster: tuple[str, ...]
    frames: int
    residual_m: float

    def as_dict(self) -> dict[str, object]:
        """The report as plain values (for diagnostics and summary.json)."""
        return {'registration': self.method, 'tracker_to_skull': self.tracker_to_skull,
                'cluster': list(self.cluster), 'registration_frames': self.frames,
                'registration_residual_m': self.residual_m}


def registration_for(recording: TrackingRecording, reference: Posture, *,
                     tracker_to_skull: RigidTransform | None = None, static_trial_s: float | None = None,
                     marker_body_coordinates: str | Path | None = None,
                     skull_marker_coordinates: str | Path | None = None) -> tuple[Registration | None,
                                                                                  RegistrationReport]:
    """The registration of ``recording`` from the given parts (module docstring), with its report.

    Parameters
    ----------
    recording : TrackingRecording
        Markers (or a pose: then only ``tracker_to_skull`` applies).
    reference : Posture
        The posture held during the static trial.
    tracker_to_skull : RigidTransform, optional
        The transform when known (default: identity, or fitted to head markers).
    static_trial_s : float, optional
        Length of the static trial at the start of the recording, s.
    marker_body_coordinates : path, optional
        Jaw markers' body coordinates (instead of a static trial or the file's own).
    skull_marker_coordinates : path, optional
        Head markers' skull coordinates: the static trial fits the transform to them.

    Raises
    ------
    TrackingFileError
        Options that contradict each other or do not apply (both body coordinates and a static
        trial, head markers without a static trial or with a transform), fewer than three jaw
        markers, or markers whose body coordinates are unknown.
    """
    where = recording.source
    if skull_marker_coordinates is not None and (tracker_to_skull is not None or not static_trial_s):
        raise TrackingFileError(f'{where}: skull marker coordinates fit the tracker-to-skull transform in a static '
                                f'trial: give static_trial_s and no tracker_to_skull')
    if recording.has_pose:
        unused = [n for n, v in (('static_trial_s', static_trial_s), ('marker_body_coordinates',
                                 marker_body_coordinates)) if v]
        if unused:
            raise TrackingFileError(f'{where}: {unused} apply to marker files; this file has poses')
        transform = tracker_to_skull or RigidTransform.identity()
        registration = None if tracker_to_skull is None else Registration(transform, (), np.zeros((0, 3)))
        return registration, RegistrationReport('pose', transform_values(transform), (), 0, float('nan'))
    _enough_markers(where, recording.marker_names)
    if static_trial_s and marker_body_coordinates is not None:
        raise TrackingFileError(f'{where}: give a static trial or marker body coordinates, not both')
    skull_markers = dict(zip(*read_marker_coordinates(skull_marker_coordinates))) if skull_marker_coordinates else {}
    try:
        if static_trial_s:
            trial = recording.times_s < recording.times_s[0] + static_trial_s
            cluster = tuple(n for n in recording.marker_names if n not in skull_markers)
            _enough_markers(where, cluster)
            registration = register_static_trial(recording.marker_names, recording.markers_m[trial], cluster,
                                                 reference.R, reference.p_m, skull_markers_m=skull_markers or None,
                                                 tracker_to_skull=tracker_to_skull)
            method, frames = 'static_trial', trial
        else:
            if marker_body_coordinates is not None:
                cluster, body = read_marker_coordinates(marker_body_coordinates)
                method = 'body_coordinates_file'
            elif recording.marker_body_m is not None:
                cluster, body, method = recording.marker_names, recording.marker_body_m, 'file_body_points'
            else:
                raise TrackingFileError(
                    f'{where}: markers without body coordinates (the file has {list(recording.marker_names)}); give '
                    f'a static trial (--static-trial-s, with --tracker-to-skull or --skull-marker-coordinates) or '
                    f'--marker-body-coordinates FILE')
            _enough_markers(where, cluster)
            registration = Registration(tracker_to_skull or RigidTransform.identity(), cluster, body)
            frames = np.ones(recording.n, dtype=bool)
        fits = fit_poses(recording.marker_names, recording.markers_m[frames], registration)
    except TrackingError as err:
        raise TrackingFileError(f'{where}: {err}') from None
    fitted = ~fits.dropout
    residual = float(np.sqrt(np.mean(fits.residual_m[fitted] ** 2))) if fitted.any() else float('nan')
    report = RegistrationReport(method, transform_values(registration.tracker_to_skull), registration.cluster_names,
                                int(fitted.sum()), residual)
    return registration, report


def _enough_markers(where: str, cluster: Sequence[str]) -> None:
    if len(cluster) < MIN_MARKERS:
        raise TrackingFileError(f'{where}: {len(cluster)} jaw marker(s) {list(cluster)}; a pose needs at least '
                                f'{MIN_MARKERS} markers (not on a line)')
