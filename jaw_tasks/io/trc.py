"""TRC marker files (OpenSim's format): a tab-separated header, then one row per frame.

Layout (OpenSim, ``PathFileType 4``)::

    PathFileType  4  (X/Y/Z)  name.trc
    DataRate  CameraRate  NumFrames  NumMarkers  Units  OrigDataRate  OrigDataStartFrame  OrigNumFrames
    100       100         501        4           mm     100           1                   501
    Frame#  Time  M1           M2          ...
                  X1  Y1  Z1   X2  Y2  Z2  ...
    1       0.0   ...

An empty (or NaN) coordinate is a marker not seen in that frame. TRC has no field for the frame
of the positions; :data:`DEFAULT_FRAME` applies unless the caller says otherwise.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from jaw_tasks.io.recording import TrackingFileError, TrackingRecording, length_scale_m

DEFAULT_FRAME = 'skull'
_HEADER_KEYS = ('DataRate', 'CameraRate', 'NumFrames', 'NumMarkers', 'Units', 'OrigDataRate',
                'OrigDataStartFrame', 'OrigNumFrames')


def _float(text: str, where: str) -> float:
    text = text.strip()
    if text == '':
        return math.nan
    try:
        return float(text)
    except ValueError:
        raise TrackingFileError(f'{where}: {text!r} is not a number') from None


def read_trc(path: str | Path, *, frame: str = DEFAULT_FRAME) -> TrackingRecording:
    """Read a TRC file (markers, unit from its ``Units`` field).

    Raises
    ------
    TrackingFileError
        Wrong header, unknown units, fewer rows or columns than the header declares, a
        non-numeric value, a time that is missing, or a marker never seen.
    """
    path = Path(path)
    lines = path.read_text().splitlines()
    name = path.name
    if len(lines) < 5 or not lines[0].startswith('PathFileType'):
        raise TrackingFileError(f'{name}: not a TRC file (line 1 must start with PathFileType)')
    keys = [k.strip() for k in lines[1].split('\t')]
    missing = [k for k in ('DataRate', 'NumFrames', 'NumMarkers', 'Units') if k not in keys]
    if missing:
        raise TrackingFileError(f'{name}: line 2 lacks header field(s) {missing}')
    values = dict(zip(keys, (v.strip() for v in lines[2].split('\t'))))
    scale = length_scale_m(values.get('Units', ''), f'{name}: Units')
    try:
        n_frames, n_markers = int(values['NumFrames']), int(values['NumMarkers'])
    except (KeyError, ValueError):
        raise TrackingFileError(f'{name}: NumFrames and NumMarkers must be integers (line 3)') from None
    labels = [s.strip() for s in lines[3].split('\t')[2:] if s.strip()]
    if len(labels) != n_markers:
        raise TrackingFileError(f'{name}: line 4 names {len(labels)} markers, NumMarkers says {n_markers}')
    rows = [(number, line) for number, line in enumerate(lines[5:], start=6) if line.strip()]
    if len(rows) < n_frames:
        raise TrackingFileError(f'{name}: truncated: {len(rows)} data rows, NumFrames says {n_frames}')
    width = 2 + 3 * n_markers
    times = np.empty(n_frames)
    xyz = np.empty((n_frames, n_markers, 3))
    for i, (number, row) in enumerate(rows[:n_frames]):
        fields = row.split('\t')
        where = f'{name}: data row {i + 1} (line {number})'
        if len(fields) < 2:
            raise TrackingFileError(f'{where}: has {len(fields)} field(s); expected Frame#, Time and coordinates')
        fields += [''] * (width - len(fields))  # trailing markers not seen may be left out
        times[i] = _float(fields[1], f'{where}, Time')
        if not math.isfinite(times[i]):
            raise TrackingFileError(f'{where}: Time is missing')
        xyz[i] = np.array([_float(f, f'{where}, coordinate') for f in fields[2:width]]).reshape(n_markers, 3)
    never = [label for j, label in enumerate(labels) if not np.isfinite(xyz[:, j]).any()]
    if never:
        raise TrackingFileError(f'{name}: marker column(s) {never} are empty or NaN in every frame')
    return TrackingRecording(times, frame=frame, marker_names=tuple(labels), markers_m=xyz * scale, source=name)


def write_trc(recording: TrackingRecording, path: str | Path, *, length_unit: str = 'mm') -> None:
    """Write the markers of ``recording`` as a TRC file (NaN coordinates as empty fields)."""
    path = Path(path)
    k = len(recording.marker_names)
    if k == 0:
        raise TrackingFileError(f'{path.name}: the recording has no markers to write')
    scale = length_scale_m(length_unit, 'length_unit')
    rate = recording.rate_hz
    n = recording.n
    out = [f'PathFileType\t4\t(X/Y/Z)\t{path.name}', '\t'.join(_HEADER_KEYS),
           '\t'.join(str(v) for v in (f'{rate:g}', f'{rate:g}', n, k, length_unit, f'{rate:g}', 1, n)),
           'Frame#\tTime\t' + '\t\t\t'.join(recording.marker_names) + '\t\t',
           '\t\t' + '\t'.join(f'{a}{j + 1}' for j in range(k) for a in 'XYZ'), '']
    values = recording.markers_m / scale
    for i in range(n):
        coords = '\t'.join('' if not math.isfinite(v) else repr(float(v)) for v in values[i].ravel())
        out.append(f'{i + 1}\t{float(recording.times_s[i])!r}\t{coords}')
    path.write_text('\n'.join(out) + '\n')
