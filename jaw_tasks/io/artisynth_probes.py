"""Readers for ArtiSynth probe files: numeric data (``.txt`` / ``.raw``) and probe definitions (``.art``).

Formats (ArtiSynth 2.x/3.x, as in ``jaw_sim/data/reference``; data README section 7):

* **Probe data**: optional header ``start stop scale`` and ``<Interpolation> <n> explicit``, then
  rows ``t v1 ... vn``. Start and stop are seconds, or nanoseconds in older files (recognised by
  a stop time above :data:`NANOSECOND_THRESHOLD`). Knot times ``t`` are probe-local: model time is
  ``start + scale * t``. Headerless ``.raw`` outputs (fixed-point columns, 1 ms) are read as
  linear data with scale 1.
* **Probe definitions** (``.art``, ``.probes``): ArtiSynth's bracketed text ``[ Class [ key=value
  ... ] ... ]``; each probe's ``props`` (which property each column group is), ``attachedFile``,
  start/stop/scale, ``active`` and ``interpolationOrder``.

Interpolation follows ArtiSynth's ``NumericList``: ``Linear`` is piecewise linear; ``Cubic`` is
the cubic Hermite curve through the knots whose tangent at a knot is the chord slope between its
two neighbours (the first and last knot: the slope of their one segment); ``Step`` holds the
value of the knot at or before t. Outside the knots the end values are held. No ROS imports:
this module is a file-format layer usable anywhere.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import CubicHermiteSpline

Array = NDArray[np.float64]

#: A header stop time above this is in nanoseconds (1e5 s would be a 28-hour run).
NANOSECOND_THRESHOLD = 1e5
INTERPOLATIONS = ('Linear', 'Cubic', 'Step')


class ProbeFormatError(ValueError):
    """A probe file that cannot be read; the message names the file and the line."""


@dataclass(frozen=True)
class ProbeData:
    """Numeric probe data: knots at model times and their values.

    Attributes
    ----------
    times_s : (n,) ndarray
        Knot times in model time, s (``start + scale * t_file``), strictly increasing.
    values : (n, k) ndarray
        Knot values, in the file's units (ArtiSynth: mm, mN or N, excitations 0..1).
    interpolation : {'Linear', 'Cubic', 'Step'}
        Interpolation between knots.
    start_s, stop_s : float
        The probe's start and stop time, s.
    scale : float
        Time scale of the file's knot times.
    source : str
        Where the data came from (file path), for messages.
    """

    times_s: Array
    values: Array
    interpolation: str
    start_s: float
    stop_s: float
    scale: float = 1.0
    source: str = ''

    @property
    def width(self) -> int:
        """Number of values per knot."""
        return int(self.values.shape[1])

    def at(self, times_s: ArrayLike) -> Array:
        """Values at model times ``times_s`` (s), shape ``(len(times_s), k)`` (or ``(k,)`` for a scalar).

        End values are held outside the knots. Raises ProbeFormatError if there are no knots.
        """
        if len(self.times_s) == 0:
            raise ProbeFormatError(f'{self.source}: probe has no data rows to interpolate')
        t = np.atleast_1d(np.asarray(times_s, dtype=float))
        tk, vk = self.times_s, self.values
        tc = np.clip(t, tk[0], tk[-1])
        if len(tk) == 1:
            out = np.repeat(vk[:1], len(t), axis=0)
        elif self.interpolation == 'Linear':
            out = np.column_stack([np.interp(tc, tk, vk[:, j]) for j in range(vk.shape[1])])
        elif self.interpolation == 'Step':
            out = vk[np.clip(np.searchsorted(tk, tc, side='right') - 1, 0, len(tk) - 1)]
        else:
            out = self._spline(tc)
        return out[0] if np.ndim(times_s) == 0 else out

    @cached_property
    def _spline(self) -> CubicHermiteSpline:
        """The cubic through the knots (built once: ~100 µs)."""
        return CubicHermiteSpline(self.times_s, self.values, _catmull_rom_slopes(self.times_s, self.values), axis=0,
                                  extrapolate=False)

    def in_window(self, t0_s: float, t1_s: float) -> ProbeData:
        """The knots with ``t0_s <= t <= t1_s`` (for comparisons over a time window)."""
        keep = (self.times_s >= t0_s) & (self.times_s <= t1_s)
        return ProbeData(self.times_s[keep], self.values[keep], self.interpolation, self.start_s, self.stop_s,
                         self.scale, self.source)


def _catmull_rom_slopes(t: Array, v: Array) -> Array:
    """Knot tangents of ArtiSynth's cubic: chord slope between the neighbours (one-sided at the ends)."""
    slopes = np.empty_like(v)
    slopes[1:-1] = (v[2:] - v[:-2]) / (t[2:] - t[:-2])[:, None]
    slopes[0] = (v[1] - v[0]) / (t[1] - t[0])
    slopes[-1] = (v[-1] - v[-2]) / (t[-1] - t[-2])
    return slopes


def _floats(tokens: list[str], where: str) -> list[float]:
    try:
        return [float(x) for x in tokens]
    except ValueError:
        raise ProbeFormatError(f'{where}: expected numbers, got {" ".join(tokens)!r}') from None


def read_probe_data(path: str | Path) -> ProbeData:
    """Read an ArtiSynth numeric probe file (``.txt`` input or ``.raw`` output, with or without header).

    Parameters
    ----------
    path : str or Path
        The file.

    Returns
    -------
    ProbeData

    Raises
    ------
    ProbeFormatError
        Empty file, malformed header, unknown interpolation, a row with the wrong number of
        values, non-numeric values, or knot times that do not increase.
    """
    path = Path(path)
    lines = [(i + 1, ln.split()) for i, ln in enumerate(path.read_text(encoding='utf-8').splitlines())]
    lines = [(i, tok) for i, tok in lines if tok]
    if not lines:
        raise ProbeFormatError(f'{path}: empty probe file (no header, no data)')
    has_header = len(lines) >= 2 and lines[1][1][0][:1].isalpha()  # line 2 names the interpolation
    if has_header:
        (n0, head), (n1, interp) = lines[0], lines[1]
        if len(head) != 3:
            raise ProbeFormatError(f'{path}:{n0}: header must be "start stop scale", got {" ".join(head)!r}')
        start, stop, scale = _floats(head, f'{path}:{n0}')
        if interp[0] not in INTERPOLATIONS:
            raise ProbeFormatError(f'{path}:{n1}: interpolation {interp[0]!r} not supported; '
                                   f'one of {INTERPOLATIONS}')
        if len(interp) < 2 or not interp[1].isdigit():
            raise ProbeFormatError(f'{path}:{n1}: expected "<Interpolation> <width> explicit", '
                                   f'got {" ".join(interp)!r}')
        width = int(interp[1])
        if stop > NANOSECOND_THRESHOLD:
            start, stop = start * 1e-9, stop * 1e-9
        if not scale > 0:
            raise ProbeFormatError(f'{path}:{n0}: time scale must be > 0, got {scale!r}')
        rows, kind = lines[2:], interp[0]
    else:
        width, rows, kind, scale = len(lines[0][1]) - 1, lines, 'Linear', 1.0
        if width < 1:
            raise ProbeFormatError(f'{path}:{lines[0][0]}: a data row needs a time and at least one value')
    data = np.empty((len(rows), width + 1))
    for r, (n, tok) in enumerate(rows):
        if len(tok) != width + 1:
            raise ProbeFormatError(f'{path}:{n}: expected a time and {width} values, got {len(tok)} numbers')
        data[r] = _floats(tok, f'{path}:{n}')
    if not np.all(np.isfinite(data)):
        bad = rows[int(np.argmin(np.isfinite(data).all(axis=1)))][0]
        raise ProbeFormatError(f'{path}:{bad}: non-finite value')
    if len(data) > 1 and not np.all(np.diff(data[:, 0]) > 0):
        bad = rows[int(np.argmin(np.diff(data[:, 0]) > 0)) + 1][0]
        raise ProbeFormatError(f'{path}:{bad}: knot times must increase strictly')
    if not has_header:
        start, stop = (float(data[0, 0]), float(data[-1, 0])) if len(data) else (0.0, 0.0)
    times = start + scale * data[:, 0] if has_header else data[:, 0]
    return ProbeData(times, data[:, 1:], kind, float(start), float(stop), float(scale), str(path))


# ---------------------------------------------------------------------------------------------- .art

@dataclass(frozen=True)
class ProbeDefinition:
    """One probe of an ArtiSynth probe definition file.

    Attributes
    ----------
    kind : str
        ArtiSynth class, e.g. ``NumericInputProbe``, ``NumericOutputProbe``.
    name : str
        The probe's name ('' if none).
    props : tuple of str
        Component property paths, one per column group, e.g. ``models/jawmodel/axialSprings/lat:excitation``.
    attached_file : str or None
        Data file (relative to the definition file's folder).
    start_s, stop_s, scale : float or None
        Times in s (nanosecond values converted) and time scale, if given.
    active : bool
        ``active=false`` marks an unused probe.
    interpolation : str or None
        ``interpolationOrder`` if given.
    fields : dict
        Every field as parsed (strings, lists), for anything else.
    """

    kind: str
    name: str
    props: tuple[str, ...]
    attached_file: str | None
    start_s: float | None
    stop_s: float | None
    scale: float | None
    active: bool
    interpolation: str | None
    fields: dict[str, Any] = field(default_factory=dict)

    @property
    def property_names(self) -> tuple[str, ...]:
        """The property part of each ``props`` path (after the colon), e.g. ``excitation``."""
        return tuple(p.rsplit(':', 1)[-1] for p in self.props)

    @property
    def component_names(self) -> tuple[str, ...]:
        """The last component of each ``props`` path, e.g. ``lat`` or ``lowerincisor``."""
        return tuple(p.rsplit(':', 1)[0].rsplit('/', 1)[-1] for p in self.props)


_TOKEN = re.compile(r'"[^"]*"|\[|\]|=|[^\s\[\]=]+')


def _parse_value(tokens: list[str], i: int, where: str) -> tuple[Any, int]:
    """Value at ``tokens[i]``: a list ``[ ... ]``, a ``Class [ fields ]`` object, or a scalar."""
    if i >= len(tokens):
        raise ProbeFormatError(f'{where}: unexpected end of file')
    tok = tokens[i]
    if tok == '[':
        items: list[Any] = []
        i += 1
        while i < len(tokens) and tokens[i] != ']':
            if not items and i + 1 < len(tokens) and tokens[i + 1] == '=':
                return _parse_fields(tokens, i - 1, where)
            value, i = _parse_value(tokens, i, where)
            items.append(value)
        if i >= len(tokens):
            raise ProbeFormatError(f'{where}: unbalanced "[" (missing "]")')
        return items, i + 1
    if tok in (']', '='):
        raise ProbeFormatError(f'{where}: unexpected {tok!r}')
    if i + 1 < len(tokens) and tokens[i + 1] == '[' and re.match(r'^[A-Za-z_][\w.]*$', tok) \
            and i + 2 < len(tokens) and i + 3 < len(tokens) and tokens[i + 3] == '=':
        fields, j = _parse_fields(tokens, i + 1, where)
        return {'__class__': tok, **fields}, j
    return tok.strip('"'), i + 1


def _parse_fields(tokens: list[str], i: int, where: str) -> tuple[dict[str, Any], int]:
    """``[ key=value ... ]`` starting at the ``[`` at ``tokens[i]``.

    Bare ``Class [ ... ]`` entries go to ``children``.
    """
    fields: dict[str, Any] = {}
    i += 1
    while i < len(tokens) and tokens[i] != ']':
        if i + 1 < len(tokens) and tokens[i + 1] == '[':
            kind = tokens[i]
            child, i = _parse_fields(tokens, i + 1, where)
            fields.setdefault('children', []).append({'__class__': kind, **child})
            continue
        if i + 1 >= len(tokens) or tokens[i + 1] != '=':
            raise ProbeFormatError(f'{where}: expected "key=value", got {tokens[i]!r}')
        key = tokens[i]
        fields[key], i = _parse_value(tokens, i + 2, where)
    if i >= len(tokens):
        raise ProbeFormatError(f'{where}: unbalanced "[" (missing "]")')
    return fields, i + 1


def read_artisynth_objects(path: str | Path) -> list[dict[str, Any]]:
    """Parse an ArtiSynth text file of objects (``Class [ key=value ... ]``, optionally inside ``[ ... ]``).

    Returns one dict per top-level object: its fields, plus ``__class__`` (and ``children`` for
    nested objects without a key, e.g. the widgets of a control panel).

    Raises
    ------
    ProbeFormatError
        Unbalanced brackets or a field that is not ``key=value``.
    """
    path = Path(path)
    where = str(path)
    tokens = _TOKEN.findall(path.read_text(encoding='utf-8'))
    if not tokens:
        raise ProbeFormatError(f'{where}: empty file')
    wrapped = tokens[0] == '['
    objects, i = [], 1 if wrapped else 0
    while i < len(tokens) and tokens[i] != ']':
        kind = tokens[i]
        if i + 1 >= len(tokens) or tokens[i + 1] != '[':
            raise ProbeFormatError(f'{where}: expected "{kind} [ ... ]"')
        fields, i = _parse_fields(tokens, i + 1, where)
        objects.append({'__class__': kind, **fields})
    if wrapped and i >= len(tokens):
        raise ProbeFormatError(f'{where}: unbalanced "[" (missing the closing "]")')
    if i + (1 if wrapped else 0) < len(tokens):
        raise ProbeFormatError(f'{where}: unexpected text after the last object: {tokens[i + 1]!r}')
    return objects


def _time(value: Any, where: str, key: str) -> float | None:
    if value is None:
        return None
    try:
        t = float(value)
    except (TypeError, ValueError):
        raise ProbeFormatError(f'{where}: {key} must be a number, got {value!r}') from None
    return t * 1e-9 if abs(t) > NANOSECOND_THRESHOLD and np.isfinite(t) else t


def read_probe_definitions(path: str | Path) -> list[ProbeDefinition]:
    """Read an ArtiSynth probe definition file (``.art`` / ``.probes``): its probes, in file order.

    Raises
    ------
    ProbeFormatError
        Malformed text (see :func:`read_artisynth_objects`), an object that is not a probe (e.g. a
        control panel), or a non-numeric time.
    """
    where = str(path)
    probes = []
    for obj in read_artisynth_objects(path):
        kind = obj['__class__']
        if not kind.endswith('Probe'):
            raise ProbeFormatError(f'{where}: holds a {kind}, not probe definitions')
        props = obj.get('props', [])
        if not isinstance(props, list):
            raise ProbeFormatError(f'{where}: probe {obj.get("name", "")!r}: props must be a list')
        probes.append(ProbeDefinition(
            kind=kind.rsplit('.', 1)[-1], name=str(obj.get('name', '')), props=tuple(str(p) for p in props),
            attached_file=obj.get('attachedFile'), start_s=_time(obj.get('startTime'), where, 'startTime'),
            stop_s=_time(obj.get('stopTime'), where, 'stopTime'),
            scale=None if 'scale' not in obj else _time(obj['scale'], where, 'scale'),
            active=str(obj.get('active', 'true')).lower() != 'false',
            interpolation=obj.get('interpolationOrder'), fields=obj))
    return probes
