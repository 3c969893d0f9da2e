"""Lint and type check as tests (the ament_lint way): ruff and mypy with the repository's pyproject.toml.

Each check also runs once on a file with a known violation, so a configuration that silently checks
nothing (wrong paths, rules switched off) fails here too.
"""
from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from tests.support.paths import REPO_ROOT as ROOT

LINTED = ['jaw_sim', 'jaw_inverse', 'jaw_tasks', 'tests', 'bench']


def _run(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, '-m', *args], cwd=cwd, capture_output=True, text=True, timeout=600)


def _python_files(paths: list[str]) -> list[Path]:
    return [f for p in paths for f in (ROOT / p).rglob('*.py')]


def test_ruff_passes_on_the_code() -> None:
    done = _run('ruff', 'check', '--no-cache', *LINTED)
    assert done.returncode == 0, done.stdout + done.stderr


def test_ruff_config_rejects_a_known_violation(tmp_path: Path) -> None:
    bad = tmp_path / 'bad.py'
    bad.write_text('"""Module."""\nimport os\n\nX = "double"\n' + 'Y = 1  # ' + 'x' * 120 + '\n')
    done = _run('ruff', 'check', '--no-cache', '--config', str(ROOT / 'pyproject.toml'), '--output-format',
                'concise', str(bad))
    assert done.returncode == 1
    for code in ('F401', 'Q000', 'E501'):  # unused import, double quotes, line > 120
        assert code in done.stdout, done.stdout


@pytest.mark.slow
def test_mypy_passes_on_the_typed_packages(tmp_path: Path) -> None:
    config = tomllib.loads((ROOT / 'pyproject.toml').read_text())['tool']['mypy']
    files = config['files']
    assert set(files) == {'jaw_sim', 'jaw_inverse', 'jaw_tasks'}  # every package, every layer
    silenced = [o['module'] for o in config.get('overrides', []) if o.get('follow_imports') == 'silent']
    assert not silenced, f'layers whose errors mypy does not report: {silenced}'
    done = _run('mypy', '--cache-dir', str(tmp_path / 'cache'))
    assert done.returncode == 0, done.stdout + done.stderr
    assert f'in {len(list(_python_files(files)))} source files' in done.stdout, done.stdout


def test_mypy_config_rejects_an_untyped_public_function(tmp_path: Path) -> None:
    bad = tmp_path / 'untyped.py'
    bad.write_text('def speed(distance_m, time_s):\n    return distance_m / time_s\n\n\nX: int = "a"\n')
    done = _run('mypy', '--config-file', str(ROOT / 'pyproject.toml'), '--cache-dir', str(tmp_path / 'cache'),
                str(bad), cwd=tmp_path)
    assert done.returncode == 1
    assert '[no-untyped-def]' in done.stdout and '[assignment]' in done.stdout, done.stdout
