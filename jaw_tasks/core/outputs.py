"""What an output folder holds: files never half-written, ``summary.json`` saying whether the run finished.

* the folders themselves are checked, locked and replaced by :mod:`jaw_tasks.core.output_paths`;
* :func:`write_text_atomic` writes a file under a temporary name and renames it when complete,
  so a reader sees the old file or the new one, never a part.
* :func:`write_status` records in ``summary.json`` whether the run in the folder is ``complete``,
  or ``incomplete`` and why (written ``incomplete`` when a run starts, so a run that was killed
  stays marked); :func:`read_status` reads it back (``jaw-lab report`` shows it).
"""
from __future__ import annotations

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
    """Write ``text`` to ``path`` through a temporary file renamed when complete; returns ``path``."""
    path = Path(path)
    tmp = path.with_name(f'.{path.name}.tmp')
    tmp.write_text(text, encoding='utf-8')
    os.replace(tmp, path)
    return path


def write_status(out: Path, status: str, reason: str = '', **content: Any) -> Path:
    """Write ``out/summary.json`` with ``status`` (``complete`` or ``incomplete``), ``reason`` and ``content``."""
    if status not in (COMPLETE, INCOMPLETE):
        raise ValueError(f'status must be {COMPLETE!r} or {INCOMPLETE!r}, got {status!r}')
    record = {'status': status, **({'reason': reason} if reason else {}), **content}
    return write_text_atomic(Path(out) / SUMMARY_FILE, json.dumps(record, indent=2, default=str))


def read_status(folder: Path) -> tuple[str, str] | None:
    """``(status, reason)`` from ``folder/summary.json``, or None if it has none (or none readable)."""
    try:
        record = json.loads((Path(folder) / SUMMARY_FILE).read_text(encoding='utf-8'))
    except (OSError, ValueError):
        return None
    if not isinstance(record, dict) or 'status' not in record:
        return None
    return str(record['status']), str(record.get('reason', ''))
