"""Whether a bag holds a complete run: the mark in ``metadata.yaml`` and how to read it back.

A bag's ``metadata.yaml`` carries rosbag2's ``custom_data`` (a string-to-string map, kept by
``ros2 bag`` tools); jaw-lab records there :data:`STATUS_KEY` (``complete`` or ``incomplete``) and,
for an incomplete run, :data:`REASON_KEY`. :func:`mark_bag` sets them after the graph ran (the
recorder closes the bag before the graph knows how the run ended); :func:`incomplete_reason` says
why a bag is not a complete run, from that mark, from a missing ``metadata.yaml`` (its writer
never closed it), or from the ``summary.json`` of the run folder around it.
"""
from __future__ import annotations

from pathlib import Path

import yaml

from jaw_tasks.core.errors import BagError
from jaw_tasks.core.outputs import COMPLETE, INCOMPLETE, read_status, write_text_atomic

STATUS_KEY = 'jaw_lab.status'
REASON_KEY = 'jaw_lab.reason'
_INFO = 'rosbag2_bagfile_information'


def mark_bag(folder: Path, status: str, reason: str = '') -> None:
    """Record ``status`` (and ``reason``) in ``folder/metadata.yaml``'s ``custom_data``.

    Raises
    ------
    BagError
        The bag folder has no readable ``metadata.yaml``.
    """
    path = Path(folder) / 'metadata.yaml'
    try:
        metadata = yaml.safe_load(path.read_text(encoding='utf-8'))
        info = metadata[_INFO]
    except (OSError, yaml.YAMLError, KeyError, TypeError) as err:
        raise BagError(f'{path}: cannot mark the bag {status}: {err}') from err
    custom = {k: v for k, v in (info.get('custom_data') or {}).items() if k not in (STATUS_KEY, REASON_KEY)}
    custom[STATUS_KEY] = status
    if status == INCOMPLETE:
        custom[REASON_KEY] = reason or 'unknown'
    info['custom_data'] = custom
    write_text_atomic(path, yaml.safe_dump(metadata, sort_keys=False, default_flow_style=False))


def bag_mark(folder: Path) -> tuple[str, str] | None:
    """``(status, reason)`` from ``folder/metadata.yaml``'s ``custom_data``, or None if unmarked or unreadable."""
    try:
        info = yaml.safe_load((Path(folder) / 'metadata.yaml').read_text(encoding='utf-8'))[_INFO]
        custom = info.get('custom_data') or {}
    except (OSError, yaml.YAMLError, KeyError, TypeError, AttributeError):
        return None
    if STATUS_KEY not in custom:
        return None
    return str(custom[STATUS_KEY]), str(custom.get(REASON_KEY, ''))


def incomplete_reason(bag: Path) -> str:
    """Why the run in ``bag`` (folder or ``.mcap`` file) is incomplete; ``''`` if nothing says it is."""
    bag = Path(bag)
    folder = bag.parent if bag.suffix == '.mcap' else bag
    if folder.is_dir() and not (folder / 'metadata.yaml').exists():
        return 'its writer did not close the bag (no metadata.yaml; `jaw-lab bag repair` recovers it)'
    mark = bag_mark(folder)
    if mark is not None and mark[0] != COMPLETE:
        return mark[1] or mark[0]
    run = read_status(folder.parent)
    if run is not None and run[0] != COMPLETE:
        return run[1] or run[0]
    return ''
