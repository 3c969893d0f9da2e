"""CSV tracking files: poses (position + quaternion or rotation vector) and/or markers.

Layout (comma-separated; ``#`` lines before the header are ``key: value`` metadata)::

    # jaw_lab tracking csv
    # frame: skull                 frame of the positions (default: option ``frame``, 'skull')
    # point: lower_incisor         body point the pose positions refer to (required for a pose)
    time_s,x_mm,y_mm,z_mm,qx,qy,qz,qw
    0.000,1.25,-80.1,-40.3,0,0,0,1

Columns (units as name suffixes; a column without a suffix takes the ``length_unit`` /
``angle_unit`` metadata line or option, else the file is refused):

* time: the one column whose name ends in a time unit, ``_s`` or ``_ms`` (``t_s``, ``time_s``,
  ``time_ms``);
* pose position: ``x_<u>, y_<u>, z_<u>`` with ``<u>`` in m, cm, mm;
* pose orientation: a quaternion ``qx, qy, qz, qw`` (normalised on reading) or a rotation vector
  (axis times angle, frame axes) ``rx_<a>, ry_<a>, rz_<a>`` with ``<a>`` in rad, deg;
* markers: ``<name>_x_<u>, <name>_y_<u>, <name>_z_<u>``.

An empty or NaN field is a sample not measured (dropout). A column that is NaN in every row, a
row with fewer fields than the header (a truncated file) or a non-number is refused.
"""
from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from jaw_tasks.io.recording import (
    ANGLE_UNITS_RAD,
    LENGTH_UNITS_M,
    TrackingFileError,
    TrackingRecording,
    angle_scale_rad,
    length_scale_m,
)

DEFAULT_FRAME = 'skull'
_TIME_UNITS_S = {'s': 1.0, 'ms': 1e-3}


def _split_unit(column: str, units: dict[str, float]) -> tuple[str, str | None]:
    """``'x_mm' -> ('x', 'mm')``; ``'x' -> ('x', None)``."""
    base, _, suffix = column.rpartition('_')
    return (base, suffix) if base and suffix in units else (column, None)


def _metadata(lines: list[str]) -> tuple[dict[str, str], int]:
    meta, i = {}, 0
    while i < len(lines) and (lines[i].startswith('#') or not lines[i].strip()):
        key, sep, value = lines[i].lstrip('#').partition(':')
        if sep:
            meta[key.strip().lower()] = value.strip()
        i += 1
    return meta, i


def _time_column(header: list[str], where: str) -> tuple[str, str]:
    """The one column whose name ends in a time unit (``t_s``, ``time_ms``, ``stamp_s``) and that unit."""
    found = [(c, unit) for c in header for base, unit in [_split_unit(c, _TIME_UNITS_S)] if unit is not None]
    if len(found) == 1:
        return found[0]
    if found:
        raise TrackingFileError(f'{where}: {len(found)} time columns {[c for c, _ in found]}; keep one '
                                f'(a name ending in _s or _ms)')
    first = header[0] if header else ''
    raise TrackingFileError(f'{where}: no time column: no column name ends in a time unit (_s, _ms); the first '
                            f'column is {first!r}; name it e.g. t_s, time_s or time_ms')


def _unit(name: str, found: str | None, declared: str | None, kind: str, where: str) -> str:
    if found is not None and declared is not None and found != declared:
        raise TrackingFileError(f'{where}: column {name!r} is in {found} but the {kind} is declared {declared!r}')
    if found is None and declared is None:
        raise TrackingFileError(f'{where}: column {name!r} has no unit; name it with a suffix or declare {kind}')
    return str(found or declared)


def read_csv_tracking(path: str | Path, *, length_unit: str | None = None, angle_unit: str | None = None,
                      frame: str | None = None, point: str | None = None) -> TrackingRecording:
    """Read a CSV tracking file (layout in the module docstring).

    Parameters
    ----------
    path : str or Path
        The ``.csv`` file.
    length_unit, angle_unit : str, optional
        Units of columns without a unit suffix (a ``# length_unit:`` line in the file also declares it).
    frame : str, optional
        Frame of the positions if the file has no ``# frame:`` line (default :data:`DEFAULT_FRAME`).
    point : str, optional
        Body point of the pose positions if the file has no ``# point:`` line; a pose needs one.

    Raises
    ------
    TrackingFileError
        Naming the missing column, unit, point or the malformed row.
    """
    path = Path(path)
    name = path.name
    lines = path.read_text().splitlines()
    meta, start = _metadata(lines)
    if start >= len(lines):
        raise TrackingFileError(f'{name}: no header line (expected a time column and pose or marker columns)')
    header = [c.strip() for c in next(csv.reader([lines[start]]))]
    declared_length = meta.get('length_unit', length_unit)
    declared_angle = meta.get('angle_unit', angle_unit)
    for label, value, units in (('length_unit', declared_length, LENGTH_UNITS_M),
                                ('angle_unit', declared_angle, ANGLE_UNITS_RAD)):
        if value is not None and value not in units:
            raise TrackingFileError(f'{name}: {label} {value!r} unknown; known units are {list(units)}')
    columns = {c: i for i, c in enumerate(header)}
    time_column, time_unit = _time_column(header, name)
    rows = list(csv.reader(lines[start + 1:]))
    rows = [r for r in rows if any(f.strip() for f in r)]
    if not rows:
        raise TrackingFileError(f'{name}: no data rows after the header')
    data = np.empty((len(rows), len(header)))
    for i, row in enumerate(rows):
        if len(row) != len(header):
            raise TrackingFileError(f'{name}: data row {i + 1} has {len(row)} fields, the header {len(header)} '
                                    f'(truncated or malformed)')
        for j, cell in enumerate(row):
            text = cell.strip()
            try:
                data[i, j] = float(text) if text else math.nan
            except ValueError:
                raise TrackingFileError(f'{name}: data row {i + 1}, column {header[j]!r}: '
                                        f'{text!r} is not a number') from None
    empty = [header[j] for j in range(len(header)) if not np.isfinite(data[:, j]).any()]
    if empty:
        raise TrackingFileError(f'{name}: column(s) {empty} are empty or NaN in every row')
    times = data[:, columns[time_column]] * _TIME_UNITS_S[time_unit]

    def vector(names: tuple[str, str, str], units: dict[str, float], declared: str | None,
               kind: str) -> np.ndarray | None:
        found = {}
        for c in header:
            base, unit = _split_unit(c, units)
            if base in names:
                found[base] = (c, unit)
            elif c.partition('_')[0] in names:
                raise TrackingFileError(f'{name}: column {c!r}: unknown unit {c.partition("_")[2]!r}; '
                                        f'known units are {list(units)}')
        if not found:
            return None
        absent = [b for b in names if b not in found]
        if absent:
            raise TrackingFileError(f'{name}: column(s) {absent} missing (have {[found[b][0] for b in found]})')
        scale = [(length_scale_m if units is LENGTH_UNITS_M else angle_scale_rad)(
            _unit(found[b][0], found[b][1], declared, kind, name), f'{name}: {kind}') for b in names]
        return np.stack([data[:, columns[found[b][0]]] * s for b, s in zip(names, scale)], axis=1)

    position = vector(('x', 'y', 'z'), LENGTH_UNITS_M, declared_length, 'length_unit')
    quaternion = [columns.get(c) for c in ('qx', 'qy', 'qz', 'qw')]
    rotvec = vector(('rx', 'ry', 'rz'), ANGLE_UNITS_RAD, declared_angle, 'angle_unit')
    R = p = None
    pose_point = meta.get('point', point)
    if position is not None or rotvec is not None or any(q is not None for q in quaternion):
        if position is None:
            raise TrackingFileError(f'{name}: orientation columns but no position columns x, y, z')
        if rotvec is not None and any(q is not None for q in quaternion):
            raise TrackingFileError(f'{name}: both a quaternion and a rotation vector; give one orientation')
        if rotvec is None and any(q is None for q in quaternion):
            raise TrackingFileError(f'{name}: position columns but no orientation: need qx, qy, qz, qw or rx, ry, rz')
        if pose_point is None:
            raise TrackingFileError(f'{name}: the pose positions do not say which body point they refer to; '
                                    f'add a "# point: <name>" line or give point (body_origin, lower_incisor, ...)')
        if rotvec is not None:
            valid = np.isfinite(rotvec).all(axis=1)
            raw = rotvec
        else:
            raw = data[:, quaternion]  # type: ignore[index]
            valid = np.asarray(np.isfinite(raw).all(axis=1))
            norms = np.linalg.norm(np.where(valid[:, None], raw, 1.0), axis=1)
            if (norms[valid] < 1e-6).any():
                zero_row = int(np.argmax(valid & (norms < 1e-6))) + 1
                raise TrackingFileError(f'{name}: zero quaternion at data row {zero_row}')
        R = np.full((len(rows), 3, 3), np.nan)
        if valid.any():
            rot = Rotation.from_rotvec(raw[valid]) if rotvec is not None else Rotation.from_quat(raw[valid])
            R[valid] = rot.as_matrix()
        p = position.copy()
        dropped = ~(valid & np.isfinite(p).all(axis=1))
        R[dropped], p[dropped] = np.nan, np.nan
    markers, marker_names = [], []
    for c in header:
        base = _split_unit(c, LENGTH_UNITS_M)[0]
        if base.endswith('_x') and base[:-2]:
            marker = base[:-2]
            cols = []
            for axis in 'xyz':
                match = next((h for h in header if _split_unit(h, LENGTH_UNITS_M)[0] == f'{marker}_{axis}'), None)
                if match is None:
                    raise TrackingFileError(f'{name}: marker {marker!r} lacks its {axis} column')
                unit_name = _unit(match, _split_unit(match, LENGTH_UNITS_M)[1], declared_length, 'length_unit', name)
                cols.append(data[:, columns[match]] * length_scale_m(unit_name, name))
            marker_names.append(marker)
            markers.append(np.stack(cols, axis=1))
    if R is None and not markers:
        raise TrackingFileError(f'{name}: neither pose columns (x, y, z + orientation) nor marker columns '
                                f'(<name>_x, <name>_y, <name>_z) in header {header}')
    return TrackingRecording(times, frame=meta.get('frame', frame or DEFAULT_FRAME), marker_names=tuple(marker_names),
                             markers_m=np.stack(markers, axis=1) if markers else np.zeros((len(rows), 0, 3)),
                             R=R, p_m=p, point=pose_point or 'body_origin', source=name)


def write_csv_tracking(recording: TrackingRecording, path: str | Path, *, length_unit: str = 'mm',
                       orientation: str = 'quaternion') -> None:
    """Write ``recording`` as a CSV tracking file (pose, if any, then markers; NaN as empty fields).

    Parameters
    ----------
    orientation : {'quaternion', 'rotvec_rad', 'rotvec_deg'}
        How the pose's orientation is written.
    """
    path = Path(path)
    scale = length_scale_m(length_unit, 'length_unit')
    if orientation not in ('quaternion', 'rotvec_rad', 'rotvec_deg'):
        raise TrackingFileError(f"orientation: {orientation!r}; allowed 'quaternion', 'rotvec_rad', 'rotvec_deg'")
    header = ['time_s']
    blocks = [recording.times_s[:, None]]
    if recording.R is not None and recording.p_m is not None:
        valid = recording.pose_valid()
        rot = np.full((recording.n, 4 if orientation == 'quaternion' else 3), np.nan)
        if valid.any():
            r = Rotation.from_matrix(recording.R[valid])
            degrees = orientation == 'rotvec_deg'
            rot[valid] = r.as_quat() if orientation == 'quaternion' else r.as_rotvec(degrees=degrees)
        unit = 'deg' if orientation == 'rotvec_deg' else 'rad'
        header += [f'{a}_{length_unit}' for a in 'xyz']
        header += ['qx', 'qy', 'qz', 'qw'] if orientation == 'quaternion' else [f'r{a}_{unit}' for a in 'xyz']
        blocks += [recording.p_m / scale, rot]
    for j, marker in enumerate(recording.marker_names):
        header += [f'{marker}_{a}_{length_unit}' for a in 'xyz']
        blocks.append(recording.markers_m[:, j] / scale)
    table = np.hstack(blocks)
    with path.open('w', newline='') as f:
        f.write(f'# jaw_lab tracking csv\n# frame: {recording.frame}\n')
        if recording.R is not None:
            f.write(f'# point: {recording.point}\n')
        writer = csv.writer(f)
        writer.writerow(header)
        for row in table:
            writer.writerow(['' if not math.isfinite(v) else repr(float(v)) for v in row])
