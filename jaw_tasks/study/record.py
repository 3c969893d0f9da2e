"""``jaw-lab study --record``: a study run also recorded through the ROS graph into its own bag.

Each worker process takes a ROS domain of its own before its first graph: it walks the domain ids
in a random order and keeps the first whose lock file (``<tmp>/jaw_lab_ros_domains/<id>.lock``) it
can ``flock``; the lock lives as long as the worker, so two workers of a study (or of two studies)
never share a domain, and a killed worker frees its id. DDS stays on shared memory
(:func:`jaw_tasks.ros.env.apply_loopback_defaults`, applied by the graph).
"""
from __future__ import annotations

import fcntl
import os
import random
import tempfile
from pathlib import Path
from typing import IO, Any

import numpy as np

from jaw_tasks.core.errors import TaskError
from jaw_tasks.core.loop import RunConfig
from jaw_tasks.core.timeseries import TimeSeries

#: ROS domain ids a worker may take (Fast DDS's usable range on Linux is 0-232; 0 is everyone's default).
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
        return int(_held['domain'])
    folder = Path(tempfile.gettempdir()) / 'jaw_lab_ros_domains'
    folder.mkdir(exist_ok=True)
    ids = list(DOMAIN_IDS)
    random.SystemRandom().shuffle(ids)
    for domain in ids:
        handle: IO[str] = open(folder / f'{domain}.lock', 'a')
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        _held.update(domain=domain, handle=handle)
        os.environ['ROS_DOMAIN_ID'] = str(domain)
        return domain
    raise TaskError(f'--record: every ROS domain id in {folder} is taken')


def record_run(task_name: str, options: dict[str, float], config: RunConfig, bag_dir: Path,
               library: TimeSeries) -> dict[str, Any]:
    """Run ``task_name`` through the ROS graph into ``bag_dir/bag``; columns for the study row.

    ``graph_max_activation_diff`` is the largest difference between the graph's and the library's
    activations (0 when the graph reproduces the library loop bit for bit, as the project's tests assert).
    """
    from jaw_tasks.ros.graph import run_graph  # noqa: PLC0415 - rclpy only with --record

    domain = claim_domain()
    graph = run_graph(task_name, config, bag_dir, task_options=options, marker_rate_hz=0.0, timeout_s=600.0)
    row: dict[str, Any] = {'bag_path': str(graph.bag_path), 'ros_domain_id': float(domain),
                           'graph_status': float(graph.exit_status), 'graph_errors': '; '.join(graph.errors)}
    if graph.series is not None and graph.series.n == library.n:
        row['graph_max_activation_diff'] = float(np.abs(graph.series['activation'] - library['activation']).max())
    else:
        row['graph_max_activation_diff'] = float('nan')
    return row
