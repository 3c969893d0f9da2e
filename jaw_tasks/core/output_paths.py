"""Output folders and files of every ``jaw-lab`` sub-command: checked first, locked, never destroying data.

One mechanism for every sub-command that writes (run, stream, experiments, report, compare,
validate, study, study-report, export, bag repair):

* :func:`check_out_dir` and :func:`check_out_file` refuse a bad output path with an
  :class:`~jaw_tasks.core.errors.InputError` (exit 2) before anything is read or created: a file
  where a folder belongs (or the reverse), a non-empty folder without ``--overwrite``, an
  ``--overwrite`` of something that is not an earlier output of the same sub-command, an output
  that holds one of the command's inputs (or lies inside one), a place that cannot be written.
* :func:`output_folder` then locks the folder (a second command writing into it at the same time
  is refused, not mixed in) and gives the place to write: the folder itself when it is new or
  empty; otherwise a sibling staging folder that :meth:`OutputFolder.commit` swaps in at the end.
  A command that fails before its commit leaves the earlier output as it was; its own partial
  output is kept beside it as ``<name>.incomplete-<UTC date-time>``.
* :func:`replaced_file` writes an output file under a temporary name renamed when complete.
* :data:`MARKER_FILE` in every output folder names the sub-command that wrote it; ``--overwrite``
  replaces only a folder whose marker names the same sub-command.
"""
from __future__ import annotations

import contextlib
import fcntl
import json
import os
import shutil
import sys
import tempfile
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

from jaw_tasks.core.errors import InputError

#: The file, in every output folder, that names the sub-command that wrote the folder.
MARKER_FILE = '.jaw-lab-output.json'


def _stderr(message: str) -> None:
    print(message, file=sys.stderr)


@dataclass
class OutputFolder:
    """Where a command writes its output folder; see :func:`output_folder`.

    Attributes
    ----------
    final : Path
        The output folder the user named.
    path : Path
        Where to write now: ``final``, or a staging sibling while an earlier output is kept.
    committed : bool
        Whether :meth:`commit` has put the output in place.
    kept : Path or None
        Where the partial output was moved when the command ended without committing while an
        earlier output was kept in ``final``.
    """

    final: Path
    path: Path
    committed: bool = False
    kept: Path | None = None

    @property
    def staged(self) -> bool:
        """True when an earlier output is kept in ``final`` until :meth:`commit`."""
        return self.path != self.final

    def final_path(self, path: Path) -> Path:
        """``path`` (below :attr:`path`) as it is named once committed (below :attr:`final`)."""
        return self.final / Path(path).relative_to(self.path)

    def relocated(self, path: Path) -> Path:
        """Where ``path`` (written below :attr:`path`) is now: below ``final`` or, not committed, ``kept``."""
        if not self.staged:
            return Path(path)
        return (self.final if self.committed else self.kept or self.path) / Path(path).relative_to(self.path)

    def commit(self) -> None:
        """Put the new output in place of the earlier one (which is then deleted)."""
        if self.staged and not self.committed:
            old = self.final.with_name(f'.{self.final.name}.jaw-lab-old-{os.getpid()}')
            os.replace(self.final, old)
            os.replace(self.path, self.final)
            shutil.rmtree(old)
        self.committed = True


def check_out_dir(out: Path, command: str, *, overwrite: bool = False, inputs: Sequence[Path] = (),
                  option: str = '--out') -> None:
    """Refuse ``out`` as ``command``'s output folder before anything is created; see the module docstring.

    Parameters
    ----------
    out : Path
        The output folder.
    command : str
        The sub-command (``run``, ``report``, ...), as its marker names it.
    overwrite : bool
        Allow replacing an earlier output of ``command`` in ``out``.
    inputs : sequence of Path
        The command's inputs: ``out`` may neither hold one nor lie inside one.
    option : str
        The option that named ``out``, for the messages.

    Raises
    ------
    InputError
        ``out`` is refused; the message names it and the reason.
    """
    out = Path(out)
    for given in inputs:
        if _inside(given, out) or _inside(out, given):
            raise InputError(f'{option} {out}: {"holds" if _inside(given, out) else "is inside"} the input '
                             f'{given} of this command; choose another {option}')
    if out.exists() and not out.is_dir():
        raise InputError(f'{option} {out}: exists and is not a folder')
    replacing = out.is_dir() and any(out.iterdir())
    if replacing:
        if not overwrite:
            raise InputError(f'{option} {out}: output folder exists and is not empty; choose another {option} '
                             'or add --overwrite')
        writer = folder_writer(out)
        if writer != command:
            found = f'written by `jaw-lab {writer}`' if writer else f'not a jaw-lab output folder (no {MARKER_FILE})'
            raise InputError(f'{option} {out}: {found}; --overwrite replaces only an earlier '
                             f'`jaw-lab {command}` output')
    _check_writable(_existing_ancestor(out.parent if replacing else out), out, option)


def check_out_file(path: Path, *, overwrite: bool = False, inputs: Sequence[Path] = (),
                   option: str = '--out') -> None:
    """Refuse ``path`` as an output file before anything is read or created.

    Raises
    ------
    InputError
        ``path`` is a folder, exists (without ``overwrite``), is one of ``inputs`` or lies inside
        one, or its folder cannot be written.
    """
    path = Path(path)
    for given in inputs:
        if _inside(path, given):
            raise InputError(f'{option} {path}: is the input {given} of this command or inside it')
    if path.is_dir():
        raise InputError(f'{option} {path}: is a folder; give a file name')
    if path.exists() and not overwrite:
        raise InputError(f'{option} {path}: exists; choose another file or add --overwrite')
    _check_writable(_existing_ancestor(path.parent), path, option)


def check_writable_dir(folder: Path, option: str) -> None:
    """Refuse an existing ``folder`` that a command changes in place (a bag to repair) if it cannot be written."""
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f'{option} {folder}: no such folder')
    _check_writable(folder, folder, option)


@contextlib.contextmanager
def output_folder(out: Path, command: str, *, overwrite: bool = False, inputs: Sequence[Path] = (),
                  option: str = '--out', notice: Callable[[str], None] = _stderr) -> Iterator[OutputFolder]:
    """Check, lock and prepare ``command``'s output folder ``out``; yield where to write.

    The folder is checked (:func:`check_out_dir`) again once it is locked. Write into the yielded
    :attr:`OutputFolder.path` and call :meth:`OutputFolder.commit` when the output is complete.
    If an earlier output was kept and the command ends without committing, its partial output is
    moved to ``<out>.incomplete-<UTC date-time>`` and ``notice`` receives a line saying so. A
    command that raises before writing anything leaves no folder behind (a refusal creates nothing).

    Raises
    ------
    InputError
        ``out`` is refused, or another command holds its lock.
    """
    out = Path(out)
    check_out_dir(out, command, overwrite=overwrite, inputs=inputs, option=option)
    with _folder_lock(out, option):
        check_out_dir(out, command, overwrite=overwrite, inputs=inputs, option=option)
        staged = out.is_dir() and any(out.iterdir())
        created = not out.exists()
        path = out.with_name(f'.{out.name}.jaw-lab-new-{os.getpid()}') if staged else out
        path.mkdir(parents=True, exist_ok=not staged)
        (path / MARKER_FILE).write_text(json.dumps({'command': command}), encoding='utf-8')
        folder = OutputFolder(out, path)
        try:
            yield folder
        except BaseException:
            if not staged and [p.name for p in path.iterdir()] == [MARKER_FILE]:  # refused before writing
                (path / MARKER_FILE).unlink()
                if created:
                    path.rmdir()
            raise
        finally:
            if folder.staged and not folder.committed:
                kept = out.with_name(f'{out.name}.incomplete-{time.strftime("%Y%m%d-%H%M%S", time.gmtime())}')
                os.replace(path, kept)
                folder.kept = kept
                notice(f'jaw-lab {command}: the earlier output in {out} is kept as it was; this incomplete '
                       f'output is in {kept}')


@contextlib.contextmanager
def replaced_file(path: Path) -> Iterator[Path]:
    """Yield a temporary name beside ``path`` (same suffix) to write; renamed to ``path`` when the block succeeds.

    A reader sees the earlier file or the complete new one, never a part; a failed write leaves
    the earlier file as it was and removes the partial one.
    """
    path = Path(path)
    partial = path.with_name(f'.{path.stem}.jaw-lab-partial-{os.getpid()}{path.suffix}')
    try:
        yield partial
        os.replace(partial, path)
    finally:
        partial.unlink(missing_ok=True)


def folder_writer(folder: Path) -> str | None:
    """The sub-command that wrote ``folder`` (its :data:`MARKER_FILE`), or None if it has no readable marker."""
    try:
        record = json.loads((Path(folder) / MARKER_FILE).read_text(encoding='utf-8'))
    except (OSError, ValueError):
        return None
    return str(record['command']) if isinstance(record, dict) and 'command' in record else None


@contextlib.contextmanager
def _folder_lock(out: Path, option: str) -> Iterator[None]:
    """Hold ``.<name>.jaw-lab-lock`` beside ``out`` (exclusive ``flock``); InputError if another process holds it."""
    out.parent.mkdir(parents=True, exist_ok=True)
    lock = out.with_name(f'.{out.name}.jaw-lab-lock')
    while True:
        fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            holder = os.read(fd, 32).decode(errors='replace').strip() or 'unknown'
            os.close(fd)
            raise InputError(f'{option} {out}: another jaw-lab command (pid {holder}) is writing there; '
                             'wait for it or choose another ' + option) from None
        try:
            same = os.stat(lock).st_ino == os.fstat(fd).st_ino  # not unlinked by a holder that just let go
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    try:
        os.ftruncate(fd, 0)
        os.write(fd, str(os.getpid()).encode())
        yield
    finally:
        lock.unlink(missing_ok=True)
        os.close(fd)


def _inside(path: Path, folder: Path) -> bool:
    """Whether ``path`` is ``folder`` or below it (after resolving links)."""
    return Path(path).resolve().is_relative_to(Path(folder).resolve())


def _existing_ancestor(path: Path) -> Path:
    """``path`` or its nearest existing ancestor; InputError-worthy problems surface in :func:`_check_writable`."""
    path = Path(os.path.abspath(path))
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def _check_writable(folder: Path, out: Path, option: str) -> None:
    """InputError naming ``out`` unless a file can be created in the existing ``folder`` (probed, then removed)."""
    if not folder.is_dir():
        raise InputError(f'{option} {out}: {folder} is not a folder')
    try:
        fd, probe = tempfile.mkstemp(prefix='.jaw-lab-write-test-', dir=folder)
    except OSError as err:
        raise InputError(f'{option} {out}: cannot write in {folder}: {err.strerror or err}') from None
    os.close(fd)
    os.unlink(probe)
