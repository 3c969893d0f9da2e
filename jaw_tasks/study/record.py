"""``jaw-lab study --record``: a study run also recorded through the ROS graph into its own bag.

Each worker process takes a ROS domain of its own before its first graph
(:func:`jaw_tasks.ros.domain.claim_domain`, a ``flock``-ed id), so two workers of a study (or of two
studies) never share a domain, and a killed worker frees its id. DDS stays on shared memory
(:func:`jaw_tasks.ros.env.apply_loopback_defaults`, applied by the graph).
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from jaw_tasks.core.loop import RunConfig
from jaw_tasks.core.timeseries import TimeSeries
from jaw_tasks.ros.domain import claim_domain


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
