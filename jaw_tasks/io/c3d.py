"""C3D tracking files (the biomechanics standard), read and written with ``ezc3d``.

A C3D file holds marker trajectories (``POINT`` group) at one rate; the length unit is
``POINT:UNITS`` (``mm`` from most systems). A marker is not seen in a frame when its coordinates
are NaN, exactly (0, 0, 0) (how many systems write a marker they lost), or its residual is negative
(the C3D convention); it is then NaN in the recording. The frames read must be the frames the
header declares (its first and last frame): a truncated file, or one whose header and
``POINT:FRAMES`` disagree, is refused with both counts, never streamed in part or padded with zeros.
jaw_lab adds a ``JAW_LAB`` group: ``FRAME`` (the frame of the positions, e.g. ``skull``) and,
optionally, ``BODY_POINTS`` (each marker's position in the jaw body frame, m, so that a pose can be
fitted without a static trial, :func:`jaw_tasks.core.tracking.fit_poses`).
"""
from __future__ import annotations

import struct
from pathlib import Path

import ezc3d
import numpy as np

from jaw_tasks.io.recording import TrackingFileError, TrackingRecording, length_scale_m

#: Frame of a file that does not name one (``JAW_LAB:FRAME``) when no option is given.
DEFAULT_FRAME = 'skull'


def _parameter(c3d: ezc3d.c3d, group: str, name: str) -> list | np.ndarray | None:
    params = c3d['parameters']
    if group not in params or name not in params[group]:
        return None
    value = params[group][name]['value']
    return None if len(value) == 0 else value


#: The C3D header's processor type byte (byte 4 of the parameter section) for big-endian (MIPS) files.
_BIG_ENDIAN_PROCESSOR = 86
#: A header's last frame at this value means "more frames than 16 bits hold" (POINT:FRAMES tells).
_HEADER_FRAMES_LIMIT = 65535


def declared_frames(path: Path) -> int | None:
    """Frames the C3D header declares (last - first + 1), or None if it cannot hold the count (> 65535)."""
    with path.open('rb') as f:
        header = f.read(512)
        f.seek(512 * (header[0] - 1) + 3 if header else 0)
        processor = f.read(1)
    if len(header) < 10 or not processor:
        raise TrackingFileError(f'{path.name}: not a readable C3D file (shorter than its header)')
    order = '>' if processor[0] == _BIG_ENDIAN_PROCESSOR else '<'
    first, last = struct.unpack_from(f'{order}HH', header, 6)
    return None if last == _HEADER_FRAMES_LIMIT else last - first + 1


def read_c3d(path: str | Path, *, length_unit: str | None = None, frame: str | None = None) -> TrackingRecording:
    """Read the markers of a C3D file.

    Parameters
    ----------
    path : str or Path
        The ``.c3d`` file.
    length_unit : str, optional
        Unit of a file without ``POINT:UNITS`` (``'m'``, ``'cm'``, ``'mm'``); must agree with the file's if both.
    frame : str, optional
        Frame of the positions when the file does not name one (default :data:`DEFAULT_FRAME`).

    Raises
    ------
    TrackingFileError
        The file cannot be parsed, has no markers, no rate, no length unit, a marker never seen,
        or fewer or more frames than its header declares.
    """
    path = Path(path)
    try:
        c3d = ezc3d.c3d(str(path))
    except (RuntimeError, OSError, ValueError) as err:
        raise TrackingFileError(f'{path.name}: not a readable C3D file ({err})') from None
    labels = _parameter(c3d, 'POINT', 'LABELS')
    points = np.asarray(c3d['data']['points'], dtype=float)
    if labels is None or points.shape[1] == 0:
        raise TrackingFileError(f'{path.name}: no markers (POINT:LABELS is empty)')
    rate = _parameter(c3d, 'POINT', 'RATE')
    if rate is None or not float(rate[0]) > 0:
        raise TrackingFileError(f'{path.name}: no sample rate (POINT:RATE missing or not > 0)')
    unit = _parameter(c3d, 'POINT', 'UNITS')
    file_unit = str(unit[0]).strip() if unit is not None and str(unit[0]).strip() else None
    if file_unit is None and length_unit is None:
        raise TrackingFileError(f'{path.name}: length unit unknown (POINT:UNITS is empty); give length_unit')
    if file_unit is not None and length_unit is not None and file_unit.lower() != length_unit.lower():
        raise TrackingFileError(f'{path.name}: POINT:UNITS says {file_unit!r} '
                                f'but length_unit {length_unit!r} was given')
    scale = length_scale_m(file_unit or str(length_unit), f'{path.name}: POINT:UNITS')
    declared = declared_frames(path)
    if declared is not None and declared != points.shape[2]:
        raise TrackingFileError(f'{path.name}: the header declares {declared} frames, the file holds '
                                f'{points.shape[2]} complete frames (POINT:FRAMES and the data read); refused, '
                                f'nothing streamed: a truncated or inconsistent file')
    names = tuple(str(s).strip() for s in labels)[: points.shape[1]]
    xyz = points[:3].transpose(2, 1, 0) * scale  # (n, k, 3)
    residuals = np.asarray(c3d['data']['meta_points']['residuals'], dtype=float)[0].T  # (n, k)
    xyz[(residuals < 0) | (xyz == 0.0).all(axis=2)] = np.nan
    never = [name for i, name in enumerate(names) if not np.isfinite(xyz[:, i]).any()]
    if never:
        raise TrackingFileError(f'{path.name}: marker(s) {never} have no valid sample (NaN or negative residual '
                                f'in every frame)')
    first = int(c3d['header']['points']['first_frame'])
    times = (first + np.arange(xyz.shape[0])) / float(rate[0])
    file_frame = _parameter(c3d, 'JAW_LAB', 'FRAME')
    body = _parameter(c3d, 'JAW_LAB', 'BODY_POINTS')
    return TrackingRecording(times, frame=str(file_frame[0]) if file_frame is not None else (frame or DEFAULT_FRAME),
                             marker_names=names, markers_m=xyz, source=path.name,
                             marker_body_m=None if body is None else np.asarray(body, dtype=float).reshape(3, -1).T)


def write_c3d(recording: TrackingRecording, path: str | Path, *, length_unit: str = 'mm') -> None:
    """Write the markers of ``recording`` to a C3D file at its (uniform) rate.

    Parameters
    ----------
    recording : TrackingRecording
        Markers to write; the sample times must be uniform (C3D has one rate).
    path : str or Path
        Output ``.c3d`` file.
    length_unit : str
        ``POINT:UNITS`` of the file; ``recording.marker_body_m`` goes to ``JAW_LAB:BODY_POINTS`` (m).

    Raises
    ------
    TrackingFileError
        No markers, or non-uniform times.
    """
    path = Path(path)
    k = len(recording.marker_names)
    if k == 0:
        raise TrackingFileError(f'{path.name}: the recording has no markers to write '
                                f'(fit landmarks from the pose first)')
    t = recording.times_s
    rate = recording.rate_hz
    if recording.n > 1 and np.abs(np.diff(t) * rate - 1.0).max() > 1e-6:
        raise TrackingFileError(f'{path.name}: C3D needs uniform sample times; resample the recording first')
    first = round(t[0] * rate) if rate > 0 else 0
    if rate > 0 and abs(first / rate - t[0]) > 1e-9:
        raise TrackingFileError(f'{path.name}: the first time {t[0]} s is not a whole number of frames at {rate} Hz')
    scale = length_scale_m(length_unit, 'length_unit')
    c3d = ezc3d.c3d()
    c3d['parameters']['POINT']['RATE']['value'] = [rate if rate > 0 else 1.0]
    c3d['parameters']['POINT']['LABELS']['value'] = recording.marker_names
    c3d['parameters']['POINT']['UNITS']['value'] = [length_unit]
    points = np.ones((4, k, recording.n))
    points[:3] = (recording.markers_m / scale).transpose(2, 1, 0)
    c3d['data']['points'] = points
    c3d.add_parameter('JAW_LAB', 'FRAME', recording.frame)
    if recording.marker_body_m is not None:
        c3d.add_parameter('JAW_LAB', 'BODY_POINTS', recording.marker_body_m.T.tolist())
    c3d['header']['points']['first_frame'] = first
    c3d.write(str(path))
