"""Read or write a tracking file by format name or file suffix.

Suffixes: ``.c3d``, ``.trc``, ``.csv``; ArtiSynth probes (``probe``, read only): a definition file
``.art`` / ``.probes`` or a probe data file ``.txt`` / ``.raw`` (:mod:`jaw_tasks.io.probe_tracking`).
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

from jaw_tasks.io.c3d import read_c3d, write_c3d
from jaw_tasks.io.csv_tracking import read_csv_tracking, write_csv_tracking
from jaw_tasks.io.probe_tracking import DATA_SUFFIXES, DEFINITION_SUFFIXES, read_probe_tracking
from jaw_tasks.io.recording import TrackingFileError, TrackingRecording
from jaw_tasks.io.trc import read_trc, write_trc

FORMATS = ('c3d', 'trc', 'csv', 'probe')
#: Formats jaw_lab writes.
WRITE_FORMATS = ('c3d', 'trc', 'csv')
#: Suffix -> format, where the suffix is not the format's name.
_SUFFIX_FORMATS = {suffix.lstrip('.'): 'probe' for suffix in (*DEFINITION_SUFFIXES, *DATA_SUFFIXES)}


def format_of(path: str | Path, fmt: str = 'auto') -> str:
    """The format of ``path``: ``fmt`` if given, else its suffix; raises naming the known formats."""
    suffix = Path(path).suffix.lstrip('.').lower()
    name = _SUFFIX_FORMATS.get(suffix, suffix) if fmt == 'auto' else fmt
    if name not in FORMATS:
        raise TrackingFileError(f'{Path(path).name}: unknown tracking format {name!r}; known formats are '
                                f'{list(FORMATS)} (by suffix: .c3d, .trc, .csv, ArtiSynth probes .art, .probes, '
                                f'.txt, .raw; or option)')
    return name


def read_tracking(path: str | Path, fmt: str = 'auto', *, length_unit: str | None = None,
                  angle_unit: str | None = None, frame: str | None = None,
                  point: str | None = None, orientation_probe: str | Path | None = None,
                  probe_rate_hz: float | None = None) -> TrackingRecording:
    """Read a tracking file; options the format does not use must not be given (they would be ignored).

    ``orientation_probe`` and ``probe_rate_hz`` are the ArtiSynth probe options
    (:func:`jaw_tasks.io.probe_tracking.read_probe_tracking`: ``orientation_probe``, ``rate_hz``).

    Raises
    ------
    TrackingFileError
        Unknown format, an option the format has no use for, or what the reader refuses.
    """
    name = format_of(path, fmt)
    if not Path(path).is_file():
        raise TrackingFileError(f'{path}: no such tracking file')
    options = (('length_unit', length_unit), ('angle_unit', angle_unit), ('frame', frame), ('point', point),
               ('orientation_probe', orientation_probe), ('probe_rate_hz', probe_rate_hz))
    given: dict[str, Any] = {k: v for k, v in options if v}
    allowed = {'c3d': ('length_unit', 'frame'), 'trc': ('frame',),
               'csv': ('length_unit', 'angle_unit', 'frame', 'point'),
               'probe': ('length_unit', 'angle_unit', 'frame', 'point', 'orientation_probe', 'probe_rate_hz')}[name]
    unused = sorted(set(given) - set(allowed))
    if unused:
        raise TrackingFileError(f'{Path(path).name}: option(s) {unused} do not apply to {name} files '
                                f'(they take {list(allowed)})')
    if name == 'probe':
        return read_probe_tracking(path, orientation_probe=orientation_probe, length_unit=length_unit,
                                   angle_unit=angle_unit, frame=frame, point=point, rate_hz=probe_rate_hz)
    reader = {'c3d': read_c3d, 'trc': read_trc, 'csv': read_csv_tracking}[name]
    return reader(path, **given)


def write_tracking(recording: TrackingRecording, path: str | Path, fmt: str = 'auto', *,
                   length_unit: str = 'mm') -> None:
    """Write ``recording`` as a tracking file of format ``fmt`` (default: by suffix)."""
    name = format_of(path, fmt)
    if name not in WRITE_FORMATS:
        raise TrackingFileError(f'{Path(path).name}: jaw_lab writes {list(WRITE_FORMATS)} files, not {name!r}')
    writer = {'c3d': write_c3d, 'trc': write_trc, 'csv': write_csv_tracking}[name]
    writer(recording, path, length_unit=length_unit)
