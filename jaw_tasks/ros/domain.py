"""A ROS domain of this process's own, so that two graphs on one machine never see each other's topics.

Every graph of jaw_lab uses the same topic names. Two graphs in one ROS domain (two ``jaw-lab
run`` at once, a benchmark beside a test run, two helpers' sessions on the default domain 0) match
each other's publishers: a recorder then records the other graph's messages too (its bag has every
``/jaw/activations`` stamp twice: ``stamps do not increase``), a controller rejects the other
streamer's targets (``stamp does not increase``), and a lock-step simulator could even step with
the other controller's answer. :func:`claim_domain` takes a domain id no other jaw_lab process on
this machine holds: it walks the ids in a random order and keeps the first whose lock file
(``<tmp>/jaw_lab_ros_domains/<id>.lock``) it can ``flock``; the lock lives as long as the process,
and a killed process frees its id. :func:`jaw_tasks.ros.graph.run_graph` claims one when
``ROS_DOMAIN_ID`` is not set; a study's workers and the benchmarks always claim theirs.
"""
from __future__ import annotations

import fcntl
import os
import random
import tempfile
from pathlib import Path
from typing import IO, Any

from jaw_tasks.core.errors import TaskError

__all__ = ['DOMAIN_IDS', 'claim_domain', 'ensure_domain']

#: ROS domain ids that may be claimed (Fast DDS's usable range on Linux is 0-232; 0 is everyone's default).
DOMAIN_IDS = range(1, 233)
_held: dict[str, Any] = {}


def claim_domain() -> int:
    """The ``ROS_DOMAIN_ID`` of this process (claimed once, then reused); sets it in ``os.environ``.

    Raises
    ------
    TaskError
        Every domain id is taken.
    """
    if 'domain' in _held:
        os.environ['ROS_DOMAIN_ID'] = str(_held['domain'])
        return int(_held['domain'])
    ids = list(DOMAIN_IDS)
    random.SystemRandom().shuffle(ids)
    for domain in ids:
        if _lock(domain):
            os.environ['ROS_DOMAIN_ID'] = str(domain)
            return domain
    raise TaskError(f'every ROS domain id in {_lock_folder()} is taken')


def _lock_folder() -> Path:
    folder = Path(tempfile.gettempdir()) / 'jaw_lab_ros_domains'
    folder.mkdir(exist_ok=True)
    return folder


def _lock(domain: int) -> bool:
    """Hold the lock of ``domain`` for the life of the process if no other process holds it."""
    handle: IO[str] = open(_lock_folder() / f'{domain}.lock', 'a')
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        handle.close()
        return False
    _held.update(domain=domain, handle=handle)
    return True


def ensure_domain() -> int:
    """``ROS_DOMAIN_ID`` if it is set (the user's choice, e.g. to watch the graph), else :func:`claim_domain`.

    A given id is locked too when no other process holds it, so that no :func:`claim_domain` elsewhere
    takes it (a claimed id colliding with one set by ``/work/shared/ros_env.sh`` crossed two graphs:
    a lock-step simulator stepped with the other graph's answers of the same stamps). If it is held
    (by the parent that claimed it for its node processes, or by the user's other run) it is used.
    """
    given = os.environ.get('ROS_DOMAIN_ID', '').strip()
    if not given:
        return claim_domain()
    if 'domain' not in _held and int(given) in DOMAIN_IDS:
        _lock(int(given))
    return int(given)
