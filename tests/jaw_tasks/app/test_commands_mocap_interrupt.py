"""Ctrl-C of ``jaw-lab stream`` (one process and ``--processes``): exit 130, summary.json incomplete, the bag marked.

The command streams the measured sydney recording (15 s, lock-step, monitor off so that nothing
else ends it) in a session of its own; once its bag holds recorded steps (a condition read from
the bag, not a delay), SIGINT goes to the whole session, as a terminal's Ctrl-C does.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from jaw_tasks.bag.reader import read_bag
from jaw_tasks.bag.status import bag_mark
from jaw_tasks.core.errors import BagError
from jaw_tasks.wire import messages as m
from tests.support.paths import REFERENCE

COMMAND = 'import sys; from jaw_tasks.app.cli import main; raise SystemExit(main(sys.argv[1:]))'


def _recorded_steps(bag: Path) -> int:
    try:
        return len(read_bag(bag, allow_truncated=True).records.get(m.MUSCLES, ()))
    except (BagError, OSError, ValueError):  # not created yet, or its first chunk not written yet
        return 0


@pytest.mark.ros
@pytest.mark.parametrize('processes', [False, True], ids=['one_process', 'processes'])
def test_ctrl_c_of_stream_exits_130_and_leaves_the_run_marked_incomplete(tmp_path: Path, processes: bool) -> None:
    out = tmp_path / 'run'
    args = ['stream', str(REFERENCE / 'sydney' / 'poseProbe.art'), '--posture', 'IP', '--h-s', '0.005',
            '--monitor', 'off', '--out', str(out), *(['--processes'] if processes else [])]
    env = {**os.environ, 'PYTHONPATH': str(Path(__file__).resolve().parents[3])}
    proc = subprocess.Popen([sys.executable, '-c', COMMAND, *args], env=env, start_new_session=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        while _recorded_steps(out / 'bag') == 0:
            assert proc.poll() is None, proc.communicate()[1].decode()[-3000:]
            time.sleep(0.2)
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 130, err.decode()[-3000:]
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['status'] == 'incomplete' and summary['reason'].startswith('interrupted')
    assert 0 < summary['steps'] < 2999  # the steps recorded before the stop
    assert bag_mark(out / 'bag') == ('incomplete', 'interrupted')
