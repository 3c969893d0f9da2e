"""jaw_tasks.ros.env: DDS stays in shared memory; only the DDS threads are demoted."""
from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from jaw_tasks.ros.graph import (
    node_environment,
)
from jaw_tasks.ros.placement import batch_dds_threads


def test_environment_is_loopback_only() -> None:
    from jaw_tasks.ros.env import apply_loopback_defaults

    env = {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET', 'ROS_LOCALHOST_ONLY': '1'}
    apply_loopback_defaults(env)
    assert env['FASTDDS_BUILTIN_TRANSPORTS'] == 'SHM' and 'ROS_AUTOMATIC_DISCOVERY_RANGE' not in env
    assert 'ROS_LOCALHOST_ONLY' not in env and env['AMENT_PREFIX_PATH'] == sys.prefix
    opted = {'JAW_LAB_NETWORK_DISCOVERY': '1', 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    apply_loopback_defaults(opted)
    assert opted['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST' and 'FASTDDS_BUILTIN_TRANSPORTS' not in opted
    assert node_environment()['FASTDDS_BUILTIN_TRANSPORTS'] == 'SHM'
    assert math.isfinite(float(os.environ.get('ROS_DOMAIN_ID', '0')))


@pytest.mark.ros
def test_batch_dds_threads_demotes_only_the_dds_threads() -> None:
    """Process mode gives the lock-step pair's DDS threads SCHED_BATCH; the node's own threads keep theirs."""
    script = ('import rclpy, sys, time\nrclpy.init()\nfrom rclpy.node import Node\nn = Node("x")\n'
              'print(1, flush=True)\ntime.sleep(60)\n')
    proc = subprocess.Popen([sys.executable, '-c', script], env=node_environment(), stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == '1'
        changed = batch_dds_threads(proc.pid)
        names = {tid: Path(f'/proc/{proc.pid}/task/{tid}/comm').read_text().strip()
                 for tid in map(int, os.listdir(f'/proc/{proc.pid}/task'))}
        assert changed and all(names[tid].startswith('dds.') for tid in changed)
        assert all(os.sched_getscheduler(tid) == os.SCHED_BATCH for tid in changed)
        assert os.sched_getscheduler(proc.pid) == os.SCHED_OTHER  # the Python thread
        assert batch_dds_threads(proc.pid, changed) == {t for t, n in names.items() if n.startswith('dds.')} - changed
    finally:
        proc.kill()
        proc.wait()
    assert batch_dds_threads(proc.pid) == set()  # ended: nothing to do, no error
