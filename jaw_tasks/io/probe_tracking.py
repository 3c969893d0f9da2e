"""ArtiSynth input probes as a tracking recording: a position probe and an axis-angle orientation probe.

Two ways in, both giving a :class:`~jaw_tasks.io.recording.TrackingRecording` of rigid-body poses:

* a **probe definition file** (``.art`` / ``.probes``): its active probes whose property is a
  position (``rigidBodies/jaw:position``: the body-frame origin; ``frameMarkers/<m>:position`` or
  ``targetPoints/<m>_ref:targetPosition`` of the markers ``lowerincisor``, ``rtmj``, ``ltmj``: that
  body point) and an orientation (``rigidBodies/jaw:orientation``), each with its ``attachedFile``;
  the definition names the point the positions refer to;
* a **probe data file** (``.txt``, ``.raw``) of positions with ``orientation_probe`` (the
  orientation probe's data file) and ``point`` (the file cannot say which point it holds);
* a **pose probe data file**: 16 values per knot, the 4x4 pose of ``rigidBodies/jaw:pose`` row
  by row (translation: the body-frame origin), as ArtiSynth's output probes record it
  (``jawPose.raw``). Its rotation is the nearest rotation matrix to the file's 3x3 block (SVD): the
  reference runs print 2 decimals, so that block is a rotation only to within rounding; a block
  further than :data:`POSE_TOLERANCE` from any rotation, or a last row other than ``0 0 0 1``, is
  refused.

Probe data files carry no units (:mod:`jaw_tasks.io.artisynth_probes` reads them): lengths are in
``length_unit`` (default ``'mm'``, the unit of ArtiSynth's jaw models JawDemo, JawLarynxDemo and
JawHemiDemo), orientations are ArtiSynth's ``AxisAngle`` numbers, 4 per knot (axis x, y, z, then
the angle in ``angle_unit``, default ``'rad'``, ArtiSynth's). The frame is ArtiSynth's world frame,
which is the skull frame of jaw_lab (``frame``, default ``'skull'``; the jaw body frame equals it
at IP).

Samples: model time is the probe's ``start + scale * t``; only the times at which both probes are
active count (the latest start to the earliest stop of the files' headers and the definitions).
Two linear probes with the same knot times give their knots as samples (the stream's SE(3)
interpolation between them is ArtiSynth's linear interpolation for a fixed rotation axis);
otherwise, or with ``rate_hz``, both probes are sampled at ``rate_hz`` (default
:data:`DEFAULT_RATE_HZ`) with ArtiSynth's interpolation (``Cubic``, ``Step``, ``Linear``).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from jaw_tasks.io.artisynth_probes import (
    ProbeData,
    ProbeDefinition,
    ProbeFormatError,
    read_probe_data,
    read_probe_definitions,
)
from jaw_tasks.io.recording import Array, TrackingFileError, TrackingRecording, angle_scale_rad, length_scale_m

#: Suffixes of probe definition files and of probe data files.
DEFINITION_SUFFIXES = ('.art', '.probes')
DATA_SUFFIXES = ('.txt', '.raw')
#: Sample rate of probes that are not linear probes with shared knots, Hz.
DEFAULT_RATE_HZ = 100.0
#: ArtiSynth marker names and the body points they are (jaw_sim/data README, landmarks).
MARKER_POINTS = {'lowerincisor': 'lower_incisor', 'rtmj': 'right_condyle', 'ltmj': 'left_condyle'}
#: Largest element of (3x3 block - nearest rotation) accepted in a pose probe (2-decimal rounding: < 0.01).
POSE_TOLERANCE = 0.02
#: Property names that hold a position, and the orientation property.
POSITION_PROPERTIES = ('position', 'targetPosition')
ORIENTATION_PROPERTY = 'orientation'
_JAW = 'jaw'


def probe_point(prop: str) -> str | None:
    """Body point whose position an ArtiSynth property path holds, or None if it holds no jaw position.

    ``.../rigidBodies/jaw:position`` is the body-frame origin; ``.../frameMarkers/lowerincisor:position``
    and ``.../targetPoints/lowerincisor_ref:targetPosition`` the lower incisor (also ``rtmj``, ``ltmj``).

    Raises
    ------
    TrackingFileError
        A position of a rigid body other than the jaw.
    """
    component, _, name = prop.rpartition(':')
    if name not in POSITION_PROPERTIES:
        return None
    parent, _, leaf = component.rpartition('/')
    if parent.endswith('rigidBodies'):
        if leaf != _JAW:
            raise TrackingFileError(f'{prop}: a position of rigid body {leaf!r}; only the jaw ({_JAW!r}) is tracked')
        return 'body_origin'
    marker = leaf.removesuffix('_ref')
    return MARKER_POINTS.get(marker)


def read_probe_tracking(path: str | Path, *, orientation_probe: str | Path | None = None,
                        length_unit: str | None = None, angle_unit: str | None = None, frame: str | None = None,
                        point: str | None = None, rate_hz: float | None = None) -> TrackingRecording:
    """Read ArtiSynth position and orientation probes as jaw poses (see the module docstring).

    Parameters
    ----------
    path : str or Path
        A probe definition file (``.art``, ``.probes``), a position probe data file, or a pose probe
        data file (16 values per knot).
    orientation_probe : str or Path, optional
        The axis-angle probe data file (with a position data file ``path``; a definition file names
        its own, a pose probe holds the orientation).
    length_unit : {'m', 'cm', 'mm'}, optional
        Unit of the positions (default ``'mm'``).
    angle_unit : {'rad', 'deg'}, optional
        Unit of the axis-angle angles (default ``'rad'``).
    frame : str, optional
        Frame of the positions (default ``'skull'``, ArtiSynth's world frame).
    point : str, optional
        Body point the positions refer to: required with a data file; overrides the definition's.
    rate_hz : float, optional
        Sample the probes at this rate, Hz (see the module docstring for the default).

    Raises
    ------
    TrackingFileError
        A file that does not read, a definition without one position probe of the jaw and one
        orientation probe, a data file without ``point`` or ``orientation_probe``, a position
        probe without 3 values per knot or an orientation probe without 4, a zero rotation axis
        with a non-zero angle, a pose probe that is no rigid pose or is given an orientation probe
        or a point other than the body origin, an unknown unit, or probes that are never active
        together.
    """
    path = Path(path)
    where = path.name
    if path.suffix.lower() in DEFINITION_SUFFIXES:
        if orientation_probe is not None:
            raise TrackingFileError(f'{where}: orientation_probe applies to a probe data file; a definition file '
                                    f'names its orientation probe')
        position, orientation, defined_point, windows = _from_definitions(path)
        point = point or defined_point
    elif (data := _data(path)).width == 16:
        return _pose_probe_tracking(data, orientation_probe, length_unit, frame, point, rate_hz)
    else:
        if point is None:
            raise TrackingFileError(f'{where}: an ArtiSynth probe data file does not say which body point its '
                                    f'positions are; give point (body_origin for rigidBodies/jaw:position, '
                                    f'lower_incisor for the lowerincisor marker) or stream the probe definition '
                                    f'(.art) that attaches the file')
        if orientation_probe is None:
            raise TrackingFileError(f'{where}: positions alone give no jaw orientation; give orientation_probe '
                                    f'(an axis-angle probe of rigidBodies/jaw:orientation, 4 values per knot)')
        position, orientation, windows = data, _data(Path(orientation_probe)), []
    scale_m = length_scale_m(length_unit or 'mm', f'{where}: length_unit')
    scale_rad = angle_scale_rad(angle_unit or 'rad', f'{where}: angle_unit')
    if position.width != 3:
        raise TrackingFileError(f'{Path(position.source).name}: a position probe has 3 values per knot (x, y, z), '
                                f'this one {position.width}')
    if orientation.width != 4:
        raise TrackingFileError(f'{Path(orientation.source).name}: an axis-angle orientation probe has 4 values per '
                                f'knot (axis x, y, z, angle), this one {orientation.width}')
    t0 = max([position.start_s, orientation.start_s] + [w[0] for w in windows])
    t1 = min([position.stop_s, orientation.stop_s] + [w[1] for w in windows])
    times = _sample_times(position, orientation, t0, t1, rate_hz, where)
    p_m = position.at(times) * scale_m
    R = _rotations(orientation.at(times), scale_rad, Path(orientation.source).name)
    return TrackingRecording(times, frame=frame or 'skull', R=R, p_m=p_m, point=point, source=where)


def _pose_probe_tracking(pose: ProbeData, orientation_probe: str | Path | None, length_unit: str | None,
                         frame: str | None, point: str | None, rate_hz: float | None) -> TrackingRecording:
    """A pose probe (16 values per knot) as poses of the body-frame origin."""
    where = Path(pose.source).name
    if orientation_probe is not None:
        raise TrackingFileError(f'{where}: a pose probe (16 values per knot) holds its orientation; '
                                f'orientation_probe applies to a position probe')
    if point not in (None, 'body_origin'):
        raise TrackingFileError(f'{where}: a pose probe gives the pose of the body frame, whose translation is '
                                f'the body origin; point {point!r} cannot apply (give body_origin or nothing)')
    times = _sample_times(pose, pose, pose.start_s, pose.stop_s, rate_hz, where)
    R, translation = rigid_poses(pose.at(times), where)
    return TrackingRecording(times, frame=frame or 'skull', R=R, p_m=translation * length_scale_m(
        length_unit or 'mm', f'{where}: length_unit'), point='body_origin', source=where)


def rigid_poses(rows: Array, where: str) -> tuple[Array, Array]:
    """Rotations ``(n, 3, 3)`` and translations ``(n, 3)`` (file units) of 4x4 poses given row by row.

    The rotation is the nearest rotation matrix to each 3x3 block (SVD, determinant +1).

    Raises
    ------
    TrackingFileError
        Rows without 16 values, a last row other than ``0 0 0 1``, or a block further than
        :data:`POSE_TOLERANCE` (any element) from its nearest rotation; the message names the sample.
    """
    rows = np.asarray(rows, dtype=float)
    if rows.ndim != 2 or rows.shape[1] != 16:
        raise TrackingFileError(f'{where}: a pose probe has 16 values per knot (a 4x4 pose row by row), '
                                f'this one {rows.shape[-1]}')
    frames = rows.reshape(-1, 4, 4)
    last = np.abs(frames[:, 3] - [0.0, 0.0, 0.0, 1.0]).max(axis=1)
    if (bad := np.flatnonzero(~(last <= 1e-9))).size:
        raise TrackingFileError(f'{where}: sample {bad[0]}: the last row of a 4x4 pose is 0 0 0 1, '
                                f'got {frames[bad[0], 3].tolist()}')
    u, _, vt = np.linalg.svd(frames[:, :3, :3])
    u[:, :, 2] *= np.sign(np.linalg.det(u @ vt))[:, None]  # a reflection's nearest rotation
    R = u @ vt
    off = np.abs(frames[:, :3, :3] - R).max(axis=(1, 2))
    if (bad := np.flatnonzero(~(off <= POSE_TOLERANCE))).size:
        raise TrackingFileError(f'{where}: sample {bad[0]}: the 3x3 block is {off[bad[0]]:.3g} (largest element) '
                                f'from the nearest rotation; at most {POSE_TOLERANCE} is accepted')
    return R, frames[:, :3, 3]


def _data(path: Path) -> ProbeData:
    try:
        return read_probe_data(path)
    except (OSError, ProbeFormatError) as err:
        raise TrackingFileError(f'{path.name}: not a readable ArtiSynth probe data file: {err}') from None


def _from_definitions(path: Path) -> tuple[ProbeData, ProbeData, str, list[tuple[float, float]]]:
    """Position probe, orientation probe, the point and the definitions' activity windows of a .art file."""
    where = path.name
    try:
        probes = [p for p in read_probe_definitions(path) if p.active and p.attached_file]
    except (OSError, ProbeFormatError) as err:
        raise TrackingFileError(f'{where}: not a readable ArtiSynth probe definition file: {err}') from None
    positions: list[tuple[ProbeDefinition, str]] = []
    orientations: list[ProbeDefinition] = []
    for probe in probes:
        if 'Input' not in probe.kind or len(probe.props) != 1:
            continue
        found = probe_point(probe.props[0])
        if found is not None:
            positions.append((probe, found))
        elif probe.props[0].endswith(f'rigidBodies/{_JAW}:{ORIENTATION_PROPERTY}'):
            orientations.append(probe)
    inputs = [p.props[0] for p in probes if 'Input' in p.kind]
    if len(positions) != 1:
        raise TrackingFileError(f'{where}: needs exactly one active input probe of a jaw position '
                                f'(rigidBodies/jaw:position or a lowerincisor/rtmj/ltmj marker position), found '
                                f'{len(positions)} among the input probes {inputs}')
    if len(orientations) != 1:
        raise TrackingFileError(f'{where}: needs exactly one active input probe of rigidBodies/jaw:orientation '
                                f'(axis-angle), found {len(orientations)} among the input probes {inputs}; '
                                f'positions alone give no jaw orientation')
    (position, point), orientation = positions[0], orientations[0]
    windows = [(p.start_s if p.start_s is not None else -np.inf, p.stop_s if p.stop_s is not None else np.inf)
               for p in (position, orientation)]
    files = [path.parent / str(p.attached_file) for p in (position, orientation)]
    return _data(files[0]), _data(files[1]), point, windows


def _sample_times(position: ProbeData, orientation: ProbeData, t0: float, t1: float, rate_hz: float | None,
                  where: str) -> Array:
    """The sample times in ``[t0, t1]``: shared linear knots, or a grid at ``rate_hz``."""
    if not t1 > t0:
        raise TrackingFileError(f'{where}: the position and orientation probes are never active together '
                                f'(latest start {t0:.6f} s, earliest stop {t1:.6f} s)')
    shared = (position.interpolation == orientation.interpolation == 'Linear'
              and position.times_s.shape == orientation.times_s.shape
              and np.allclose(position.times_s, orientation.times_s, rtol=0.0, atol=1e-9))
    if rate_hz is None and shared:
        keep = (position.times_s >= t0 - 1e-9) & (position.times_s <= t1 + 1e-9)
        times = position.times_s[keep]
    else:
        rate = DEFAULT_RATE_HZ if rate_hz is None else float(rate_hz)
        if not (np.isfinite(rate) and rate > 0):
            raise TrackingFileError(f'{where}: rate_hz must be > 0, got {rate_hz!r}')
        times = t0 + np.arange(int(np.floor((t1 - t0) * rate + 1e-9)) + 1) / rate
    if len(times) < 2:
        raise TrackingFileError(f'{where}: {len(times)} sample(s) between {t0:.6f} s and {t1:.6f} s; a stream '
                                f'needs at least 2')
    return times


def _rotations(axis_angle: Array, scale_rad: float, where: str) -> Array:
    """Rotation matrices of ArtiSynth axis-angle rows (axis normalised, angle scaled to rad)."""
    axis, angle = axis_angle[:, :3], axis_angle[:, 3] * scale_rad
    norm = np.linalg.norm(axis, axis=1)
    bad = (norm < 1e-12) & (angle != 0.0)
    if bad.any():
        raise TrackingFileError(f'{where}: zero rotation axis with a non-zero angle at sample {int(np.argmax(bad))}')
    unit = np.divide(axis, norm[:, None], out=np.zeros_like(axis), where=norm[:, None] >= 1e-12)
    return Rotation.from_rotvec(unit * angle[:, None]).as_matrix()
