"""jaw_tasks.ros.domain: each process claims a ROS domain no other one holds, and keeps a domain it is given."""
from __future__ import annotations

import fcntl
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from tests.support.paths import checkout_env

#: A child that takes its domain (twice: the same), prints it, and holds it until its stdin closes.
HOLD = ('import os, sys\nfrom jaw_tasks.ros.domain import ensure_domain\n'
        'd = ensure_domain()\nassert ensure_domain() == d == int(os.environ["ROS_DOMAIN_ID"])\n'
        'print(d, flush=True)\nsys.stdin.read()\n')


def _holder(env_domain: str | None = None) -> tuple[subprocess.Popen[str], int]:
    env = checkout_env()
    env.pop('ROS_DOMAIN_ID', None)
    if env_domain is not None:
        env['ROS_DOMAIN_ID'] = env_domain
    proc = subprocess.Popen([sys.executable, '-c', HOLD], stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=env,
                            text=True)
    assert proc.stdout is not None
    return proc, int(proc.stdout.readline())


def _release(proc: subprocess.Popen[str]) -> None:
    assert proc.stdin is not None
    proc.stdin.close()
    assert proc.wait(timeout=30) == 0


def test_processes_without_a_domain_claim_different_ones_and_free_them_at_exit() -> None:
    holders = [_holder() for _ in range(6)]
    try:
        domains = [domain for _, domain in holders]
        assert len(set(domains)) == len(domains)
        assert all(1 <= d <= 232 for d in domains)
        lock_dir = Path(tempfile.gettempdir()) / 'jaw_lab_ros_domains'
        assert all((lock_dir / f'{d}.lock').exists() for d in domains)
    finally:
        for proc, _ in holders:
            _release(proc)
    with open(lock_dir / f'{domains[0]}.lock', 'a') as handle:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        fcntl.flock(handle, fcntl.LOCK_UN)


def test_a_domain_given_in_the_environment_is_kept() -> None:
    proc, domain = _holder('57')
    _release(proc)
    assert domain == 57



def test_a_domain_given_in_the_environment_is_locked_so_no_claim_takes_it() -> None:
    """A given id (``ros_env.sh`` sets one) is held while the process lives: a claim elsewhere skips it."""
    lock_dir = Path(tempfile.gettempdir()) / 'jaw_lab_ros_domains'
    lock_dir.mkdir(exist_ok=True)
    for free in range(232, 0, -1):  # an id no process holds now
        with open(lock_dir / f'{free}.lock', 'a') as handle:
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                continue
            fcntl.flock(handle, fcntl.LOCK_UN)
            break
    proc, domain = _holder(str(free))
    try:
        assert domain == free
        with open(lock_dir / f'{free}.lock', 'a') as handle, pytest.raises(OSError):
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    finally:
        _release(proc)

#: A lock-step graph (one process, no markers) of argv[1] s; prints its exit status and recorded activations.
GRAPH = ('import sys, tempfile\nfrom pathlib import Path\nfrom jaw_tasks.core.loop import RunConfig\n'
         'from jaw_tasks.ros.graph import run_graph\nwith tempfile.TemporaryDirectory() as tmp:\n'
         "    r = run_graph('rest_to_open', RunConfig(), Path(tmp), task_options={'duration_s': float(sys.argv[1])},\n"
         '                  marker_rate_hz=0.0, activation_timeout_s=20.0, timeout_s=120)\n'
         "    print(r.exit_status, r.recorded.get('/jaw/activations'), r.errors)\n")


def _two_graphs_at_once(domain: str | None, duration_s: float) -> list[str]:
    env = checkout_env()
    env.pop('ROS_DOMAIN_ID', None)
    if domain is not None:
        env['ROS_DOMAIN_ID'] = domain
    procs = [subprocess.Popen([sys.executable, '-c', GRAPH, str(duration_s)], stdout=subprocess.PIPE,
                              stderr=subprocess.DEVNULL, env=env, text=True) for _ in range(2)]
    return [proc.communicate(timeout=300)[0].strip().splitlines()[-1] for proc in procs]


@pytest.mark.slow
@pytest.mark.ros
def test_two_graphs_at_once_never_cross_their_topics() -> None:
    # without ROS_DOMAIN_ID each run_graph claims a domain: both runs are complete, 200 answers each
    separate = _two_graphs_at_once(None, 0.2)
    assert separate == ['0 200 ()', '0 200 ()'], separate
    # the control: both in one domain (runs long enough to overlap), they cross: a recorder records the other
    # graph's answers too ('stamps do not increase'), or a simulator misses its own controller's answer (timeout)
    crossed = _two_graphs_at_once(os.environ['ROS_DOMAIN_ID'], 2.0)
    assert crossed != ['0 2000 ()', '0 2000 ()'], crossed
