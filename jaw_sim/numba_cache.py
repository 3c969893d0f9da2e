"""Where numba caches the compiled kernels: a folder named for the source of every kernel module.

numba's on-disk cache checks only the file that defines a kernel: a cached kernel keeps the
compiled code of the kernels it calls from other files after those are edited (numba 0.68.1:
``g`` calling ``f`` from another module returned ``f``'s old value after ``f`` was edited).
``jaw_sim.fused`` calls ``jaw_sim.kernels``, ``jaw_inverse.fused`` both, and the compiled loop all
of them, so an edit to one kernel could silently run stale code in another. Keying the cache
folder on a digest of every kernel module's source makes any edit start from an empty cache (one
compilation, about 30 s), and old folders are never read again.
"""
from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

import numba

#: The packages whose modules may hold kernels (a module holds kernels if its source has ``@jit``).
KERNEL_PACKAGES = ('jaw_sim', 'jaw_inverse', 'jaw_tasks/core')
#: Text that marks a module holding kernels (the decorator of :mod:`jaw_sim.so3_kernels`).
KERNEL_MARK = '@jit'


def kernel_source_digest(root: Path) -> str:
    """SHA-256 (16 hex digits) of the path and text of every kernel module below ``root``'s packages."""
    digest = hashlib.sha256()
    for package in KERNEL_PACKAGES:
        for path in sorted((root / package).rglob('*.py')):
            text = path.read_bytes()
            if KERNEL_MARK.encode() in text:
                digest.update(path.relative_to(root).as_posix().encode() + b'\0' + text + b'\0')
    return digest.hexdigest()[:16]


def cache_folder(root: Path, environ: dict[str, str] | os._Environ[str] = os.environ) -> Path:
    """The cache folder for the kernels below ``root``: ``<base>/jaw_lab-<digest>``.

    ``<base>`` is ``NUMBA_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/numba`` (``~/.cache/numba``),
    else, if that cannot be written, the temporary folder.
    """
    given = environ.get('NUMBA_CACHE_DIR')
    if given:
        base = Path(given)
    else:
        home = environ.get('XDG_CACHE_HOME') or str(Path.home() / '.cache')
        base = Path(home) / 'numba'
        if not _writable(base):
            base = Path(tempfile.gettempdir()) / 'numba'
    return base / f'jaw_lab-{kernel_source_digest(root)}'


def _writable(folder: Path) -> bool:
    """Whether ``folder`` exists (made if missing) and this process may write into it."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return False
    return os.access(folder, os.W_OK)


def use_kernel_cache() -> Path:
    """Point numba's cache at :func:`cache_folder` for this installation; call before any ``@jit``."""
    folder = cache_folder(Path(__file__).resolve().parents[1])
    folder.mkdir(parents=True, exist_ok=True)
    numba.config.CACHE_DIR = str(folder)
    return folder
