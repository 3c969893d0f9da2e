"""Validated configuration: YAML/mapping -> frozen dataclasses, with errors that name the field.

Every configuration dataclass of the project (simulator, controller, tasks) is read through
:func:`dataclass_from_mapping`, so unknown keys, wrong types and out-of-range values are refused
the same way everywhere: the message names the dotted field and what is allowed.
"""
from __future__ import annotations

import dataclasses
import inspect
import math
import re
import types
import typing
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, TypeVar

import yaml

from jaw_sim.errors import ConfigError

T = TypeVar('T')


def load_yaml(path: str | Path) -> dict[str, Any]:
    """Read a YAML mapping from ``path``.

    Parameters
    ----------
    path : str or Path
        File to read.

    Returns
    -------
    dict
        The top-level mapping (empty if the file is empty).

    Raises
    ------
    ConfigError
        The file is missing, is not valid YAML (the message gives line and column) or its top
        level is not a mapping.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding='utf-8')
    except OSError as err:
        raise ConfigError(f'{path}: cannot read configuration file ({err.strerror})') from err
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        mark = getattr(err, 'problem_mark', None)
        where = f' at line {mark.line + 1}, column {mark.column + 1}' if mark else ''
        raise ConfigError(f'{path}: malformed YAML{where}: {getattr(err, "problem", err)}') from err
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f'{path}: top level must be a mapping, got {type(data).__name__}')
    return data


#: A numpydoc entry line: ``name[, name ...] : type`` (the names are what the dataclass fields are called).
_ENTRY = re.compile(r'^(?P<names>[A-Za-z_]\w*(?:\s*,\s*[A-Za-z_]\w*)*)\s*:')


def field_descriptions(cls: type) -> dict[str, str]:
    """The description of every field of the dataclass ``cls``, from its numpydoc ``Parameters`` section.

    The one source of a configuration field's documentation: ROS parameter descriptions
    (:mod:`jaw_tasks.ros.parameters`) are these texts. An entry may name several fields
    (``w_motion, w_force : float``); its text is the indented lines under it, joined by spaces.

    Parameters
    ----------
    cls : type
        A dataclass whose docstring has a numpydoc ``Parameters`` section.

    Returns
    -------
    dict
        Field name -> description, in field order.

    Raises
    ------
    ConfigError
        A field has no entry, or an entry no text.
    """
    lines = inspect.cleandoc(cls.__doc__ or '').splitlines()
    entries: dict[str, list[str]] = {}
    current: list[str] = []
    section = ''
    for i, line in enumerate(lines):
        if i + 1 < len(lines) and lines[i + 1].strip() and set(lines[i + 1].strip()) == {'-'}:
            section = line.strip()
            current = []
            continue
        if section != 'Parameters' or set(line.strip()) == {'-'}:
            continue
        entry = _ENTRY.match(line)
        if entry and not line.startswith(' '):
            current = []
            for name in re.split(r'\s*,\s*', entry['names']):
                entries[name] = current
        elif line.strip():
            current.append(line.strip())
    out = {}
    for f in dataclasses.fields(cls):
        text = ' '.join(entries.get(f.name, ()))
        if not text:
            raise ConfigError(f'{cls.__name__}.{f.name}: no description in the Parameters section of its docstring')
        out[f.name] = text
    return out


def check_choice(field: str, value: Any, allowed: Sequence[Any]) -> Any:
    """Return ``value`` if it is one of ``allowed``, else raise ConfigError naming ``field``."""
    if value not in allowed:
        raise ConfigError(f'{field}: {value!r} is not allowed; choose one of {list(allowed)}')
    return value


def check_range(field: str, value: Any, lo: float | None = None, hi: float | None = None, *,
                lo_open: bool = False, hi_open: bool = False) -> float:
    """Return ``value`` as float if it is finite and within the bounds, else raise ConfigError.

    Parameters
    ----------
    field : str
        Dotted name of the field, used in the message (include the unit, e.g. ``'h_s'``).
    value : Any
        The value to check; bools are refused.
    lo, hi : float, optional
        Bounds; ``None`` means unbounded.
    lo_open, hi_open : bool
        Whether the bound itself is excluded.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f'{field}: expected a number, got {value!r}')
    value = float(value)
    lo_txt = '-inf' if lo is None else repr(lo)
    hi_txt = 'inf' if hi is None else repr(hi)
    interval = f'{"(" if lo_open or lo is None else "["}{lo_txt}, {hi_txt}{")" if hi_open or hi is None else "]"}'
    bad_lo = lo is not None and (value < lo or (lo_open and value == lo))
    bad_hi = hi is not None and (value > hi or (hi_open and value == hi))
    if not math.isfinite(value):
        bounds = f'; allowed {interval}' if lo is not None or hi is not None else ''
        raise ConfigError(f'{field}: {value!r} is not a finite number{bounds}')
    if bad_lo or bad_hi:
        raise ConfigError(f'{field}: {value!r} is out of range; allowed {interval}')
    return value


def _coerce(field: str, value: Any, hint: Any) -> Any:
    origin = typing.get_origin(hint)
    args = typing.get_args(hint)
    if isinstance(hint, type) and dataclasses.is_dataclass(hint):
        if not isinstance(value, Mapping):
            raise ConfigError(f'{field}: expected a mapping, got {value!r}')
        return dataclass_from_mapping(hint, value, field)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        inner = [a for a in args if a is not type(None)]
        return _coerce(field, value, inner[0])
    if origin is typing.Literal:
        return check_choice(field, value, args)
    if origin in (tuple, list):
        if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
            raise ConfigError(f'{field}: expected a list, got {value!r}')
        item = args[0] if args else Any
        return tuple(_coerce(f'{field}[{i}]', v, item) for i, v in enumerate(value))
    if origin is dict:
        if not isinstance(value, Mapping):
            raise ConfigError(f'{field}: expected a mapping, got {value!r}')
        return {str(k): _coerce(f'{field}.{k}', v, args[1]) for k, v in value.items()}
    if hint is float:
        return check_range(field, value)
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(f'{field}: expected true or false, got {value!r}')
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f'{field}: expected an integer, got {value!r}')
        return value
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(f'{field}: expected a string, got {value!r}')
        return value
    return value


def dataclass_from_mapping(cls: type[T], mapping: Mapping[str, Any], where: str = '') -> T:
    """Build the frozen dataclass ``cls`` from ``mapping``, validating every field.

    Missing keys take the dataclass defaults; unknown keys are refused with the list of allowed
    keys; values are coerced by the type hints (float, int, bool, str, Literal choices, tuples,
    nested dataclasses). The dataclass's own ``__post_init__`` then checks ranges.

    Parameters
    ----------
    cls : type
        A dataclass type.
    mapping : Mapping
        Field values.
    where : str
        Prefix for field names in messages (e.g. ``'sim.yaml: model'``).

    Raises
    ------
    ConfigError
        An unknown key, a value of the wrong type or out of range.
    """
    prefix = f'{where}.' if where else ''
    hints = typing.get_type_hints(cls)
    fields = {f.name for f in dataclasses.fields(cls) if f.init}  # type: ignore[arg-type]
    unknown = sorted(set(mapping) - fields)
    if unknown:
        raise ConfigError(f'{prefix}{unknown[0]}: unknown key; allowed keys are {sorted(fields)}')
    values = {k: _coerce(prefix + k, v, hints[k]) for k, v in mapping.items()}
    try:
        return cls(**values)
    except ConfigError as err:
        raise ConfigError(f'{prefix}{err}' if prefix and not str(err).startswith(prefix) else str(err)) from None
