"""Output folders that are never overwritten, nor half-written silently.

* :func:`prepare_out_dir` refuses a non-empty folder unless told ``overwrite`` (and then only an
  earlier jaw-lab output, one with ``summary.json``), and turns an unwritable place into an
  :class:`~jaw_tasks.core.errors.InputError` naming the path.
* :func:`write_text_atomic` writes a file under a temporary name and renames it when complete,
  so a reader sees the old file or the new one, never a part.
* :func:`write_status` records in ``summary.json`` whether the run in the folder is ``complete``,
  or ``incomplete`` and why (written ``incomplete`` when a run starts, so a run that was killed
  stays marked); :func:`read_status` reads it back (``jaw-lab report`` shows it).
"""
from __future__ import annotations

import json
import os
import shutil
from pathlib import Path
from typing import Any

from jaw_tasks.core.errors import InputError

SUMMARY_FILE = 'summary.json'
COMPLETE = 'complete'
INCOMPLETE = 'incomplete'
#: Reason recorded when a run starts; it stays if the process is killed.
STARTED_REASON = 'the run started and has not finished (still running, or killed)'


def prepare_out_dir(out: Path, *, overwrite: bool = False) -> Path:
    """Create the output folder ``out``; refuse a non-empty one unless ``overwrite``.

    Parameters
    ----------
    out : Path
        The folder.
    overwrite : bool
        Empty a non-empty ``out`` first. Only an earlier jaw-lab output folder (it has
        ``summary.json``) is emptied; any other non-empty folder is refused.

    Raises
    ------
    InputError
        ``out`` is a file, is not empty (and not ``overwrite``), or cannot be created.
    """
    out = Path(out)
    try:
        if out.exists() and not out.is_dir():
            raise InputError(f'--out {out}: exists and is not a folder')
        if out.is_dir() and any(out.iterdir()):
            if not overwrite:
                raise InputError(f'--out {out}: output folder exists and is not empty; choose another '
                                 '--out or add --overwrite')
            if not (out / SUMMARY_FILE).exists():
                raise InputError(f'--out {out}: --overwrite empties only an earlier jaw-lab output folder '
                                 f'(with {SUMMARY_FILE}); this one has none')
            for entry in out.iterdir():
                shutil.rmtree(entry) if entry.is_dir() and not entry.is_symlink() else entry.unlink()
        out.mkdir(parents=True, exist_ok=True)
        probe = out / '.jaw_lab_write_test'
        probe.write_bytes(b'')
        probe.unlink()
    except OSError as err:
        raise InputError(f'--out {out}: cannot write there: {err.strerror or err}') from err
    return out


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
