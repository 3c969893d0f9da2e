"""npm packages for the tests that run Node.js scripts (Foxglove's decoders, the browser driver)."""
from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

NPM = shutil.which('npm')


def installed_copy(source: Path, script: str, folder: Path) -> Path:
    """Copy ``source``'s ``package.json`` and ``script`` into ``folder``, ``npm install`` there; the script's path.

    The versions are those pinned in ``package.json``; the npm cache makes a repeated install quick.
    """
    assert NPM is not None, 'npm is not installed (apt-get install nodejs npm)'
    for name in ('package.json', script):
        shutil.copy(source / name, folder / name)
    done = subprocess.run([NPM, 'install', '--no-audit', '--no-fund', '--loglevel=error'], cwd=folder,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, f'npm install failed:\n{done.stdout}\n{done.stderr}'
    return folder / script
