"""jaw_tasks.app.commands_analysis: `jaw-lab report` exit statuses."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from jaw_tasks.core.tasks import make_task
from tests.support.paths import checkout_env
from tests.support.report_cases import (
    LibraryRun,
    _truncate,
    record_library_run,
)


def _cli(*args: str) -> subprocess.CompletedProcess:
    """``jaw-lab ARGS`` with the analysis commands, in a fresh process (as a user runs it)."""
    code = 'import sys; from jaw_tasks.app.cli import main; sys.exit(main(sys.argv[1:]))'
    env = checkout_env()
    return subprocess.run([sys.executable, '-c', code, *args], env=env, capture_output=True, text=True, timeout=300)


def test_report_command_exit_status(runs: dict[str, LibraryRun], tmp_path: Path) -> None:
    good = runs['open_to_close'].bag
    done = _cli('report', str(good), '--out', str(tmp_path / 'ok'))
    assert done.returncode == 0, done.stderr
    assert 'report.html' in done.stdout and (tmp_path / 'ok' / 'paper_postures.png').stat().st_size > 10_000
    layout = good.parent / f'{good.name}.foxglove_layout.json'  # beside the bag
    assert f'Foxglove layout: {layout}' in done.stdout and json.loads(layout.read_text())['version'] == 1
    bad = record_library_run(make_task('clench_ip', duration_s=0.05, force_ramp_s=0.02), tmp_path / 'cut')
    mcap = _truncate(bad)
    done = _cli('report', str(good), str(bad.bag), '--out', str(tmp_path / 'partly'))
    assert done.returncode == 1
    assert str(mcap) in done.stderr and 'truncated' in done.stderr
    assert '(1 of 2 bags)' in done.stdout
