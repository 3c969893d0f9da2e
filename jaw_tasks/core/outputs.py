"""What an output folder holds: files never half-written, ``summary.json`` saying whether the run finished.

* the folders themselves are checked, locked and replaced by :mod:`jaw_tasks.core.output_paths`;
* :func:`write_text_atomic` writes a file under a temporary name and renames it when complete,
  so a reader sees the old file or the new one, never a part.
* :func:`write_status` records in ``summary.json`` whether the run in the folder is ``complete``,
  or ``incomplete`` and why (written ``incomplete`` when a run starts, so a run that was killed
  stays marked); :func:`read_status` reads it back (``jaw-lab report`` shows it).
"""
from __future__ import annotations

import errno
import json
import os
from pathlib import Path
from typing import Any

SUMMARY_FILE = 'summary.json'
COMPLETE = 'complete'
INCOMPLETE = 'incomplete'
#: Reason recorded when a run starts; it stays if the process is killed.
STARTED_REASON = 'the run started and has not finished (still running, or killed)'


def write_text_atomic(path: Path, text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary file renamed when complete; returns ``path``.

    Raises
    ------
    OSError
        Naming ``path`` (the temporary file is removed), e.g. when the disk is full.
    """
    path = Path(path)
    tmp = path.with_name(f'.{path.name}.tmp')
    try:
        tmp.write_text(text, encoding='utf-8')
        os.replace(tmp, path)
    except OSError as err:
        tmp.unlink(missing_ok=True)
        raise naming(err, path) from err
    return path


def naming(err: OSError, path: Path) -> OSError:
    """``err`` (e.g. "No space left on device" from a write, which names no file) as an OSError naming ``path``."""
    return OSError(err.errno, err.strerror or str(err), str(path))


def write_status(out: Path, status: str, reason: str = '', **content: Any) -> Path:
    """Write ``out/summary.json`` with ``status`` (``complete`` or ``incomplete``), ``reason`` and ``content``.

    On a full disk (no room for the temporary copy) an ``incomplete`` status is written over the
    earlier ``summary.json`` in its place (its space reused), so that a run stopped by a full
    disk is still marked; if even that fails, the OSError names the file.
    """
    if status not in (COMPLETE, INCOMPLETE):
        raise ValueError(f'status must be {COMPLETE!r} or {INCOMPLETE!r}, got {status!r}')
    record = {'status': status, **({'reason': reason} if reason else {}), **content}
    text = json.dumps(record, indent=2, default=str)
    path = Path(out) / SUMMARY_FILE
    try:
        return write_text_atomic(path, text)
    except OSError as err:
        if err.errno != errno.ENOSPC or status != INCOMPLETE or not path.exists():
            raise
        try:
            with open(path, 'r+', encoding='utf-8') as handle:  # the earlier summary's space
                handle.truncate(0)
                handle.write(json.dumps({'status': status, 'reason': reason}, indent=2))
        except OSError as again:
            raise naming(again, path) from err
        return path


def read_status(folder: Path) -> tuple[str, str] | None:
    """``(status, reason)`` from ``folder/summary.json``, or None if it has none (or none readable)."""
    try:
        record = json.loads((Path(folder) / SUMMARY_FILE).read_text(encoding='utf-8'))
    except (OSError, ValueError):
        return None
    if not isinstance(record, dict) or 'status' not in record:
        return None
    return str(record['status']), str(record.get('reason', ''))
