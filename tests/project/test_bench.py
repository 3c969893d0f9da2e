"""Every benchmark in ``bench/`` imports: the modules and test helpers it uses still exist.

``./run.sh bench`` runs them all (minutes); this only imports each, in one fresh process (a
benchmark's work is under ``if __name__ == '__main__'``).
"""
from __future__ import annotations

import subprocess
import sys

from tests.support.paths import REPO_ROOT

BENCHES = sorted(path.stem for path in (REPO_ROOT / 'bench').glob('bench_*.py'))


def test_every_benchmark_imports() -> None:
    assert len(BENCHES) >= 10
    script = ('import importlib, sys\nsys.path[:0] = ["bench", "."]\n'
              f'for name in {BENCHES!r}:\n    importlib.import_module(name)\nprint("imported")')
    done = subprocess.run([sys.executable, '-c', script], cwd=REPO_ROOT, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
