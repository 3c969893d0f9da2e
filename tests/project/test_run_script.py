"""``run.sh`` and ``.ci/run`` leave ``ROS_DOMAIN_ID`` unset: the product claims a domain per graph (issue 25 item 7).

Two runs started from two shells once collided: ``run.sh`` exported a random id (1-100) when none
was set, so the product's own domain lock (:mod:`jaw_tasks.ros.domain`) was skipped. Here a
graph started through ``run.sh`` while another process holds a domain must claim one of its own.
"""
from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from tests.support.paths import REPO_ROOT, checkout_env

#: A process that claims a domain the way every graph does, prints it, and holds it until its stdin closes.
HOLD = ('import sys\nfrom jaw_tasks.ros.domain import ensure_domain\n'
        'print(ensure_domain(), flush=True)\nsys.stdin.read()\n')


@pytest.mark.parametrize('script', ['run.sh', '.ci/run'])
def test_the_scripts_set_no_ros_domain(script: str) -> None:
    text = (REPO_ROOT / script).read_text()
    assert not re.search(r'^\s*(export\s+)?ROS_DOMAIN_ID=', text, re.MULTILINE), script


@pytest.mark.ros
@pytest.mark.slow
def test_a_graph_run_through_run_sh_claims_a_domain_no_other_graph_holds(tmp_path: Path) -> None:
    env = checkout_env()
    env.pop('ROS_DOMAIN_ID', None)
    holder = subprocess.Popen([sys.executable, '-c', HOLD], stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=env,
                              text=True)
    try:
        assert holder.stdout is not None
        held = int(holder.stdout.readline())
        done = subprocess.run([str(REPO_ROOT / 'run.sh'), 'run', 'rest_to_open', '--duration-s', '0.02',
                               '--out', str(tmp_path / 'run')], env=env, capture_output=True, text=True, timeout=900)
    finally:
        assert holder.stdin is not None
        holder.stdin.close()
        holder.wait(timeout=60)
    assert done.returncode == 0, done.stderr
    domain = json.loads((tmp_path / 'run' / 'summary.json').read_text())['ros_domain']
    assert domain['claimed'] and domain['id'] != held and 1 <= domain['id'] <= 232
