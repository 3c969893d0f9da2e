"""Graph runs (one process, processes) and the library runs they must equal, shared by the ROS tests."""
from __future__ import annotations

import numpy as np
import pytest

from jaw_tasks.core.loop import RunConfig, run_task
from jaw_tasks.core.tasks import make_task
from jaw_tasks.core.timeseries import TimeSeries
from jaw_tasks.ros.graph import (
    run_graph,
)

SHORT = {'duration_s': 0.1}


#: Columns compared between the graph and the library (activations, pose, muscle and constraint forces).
COMPARED = ('activation', 'p_m', 'quaternion', 'twist', 'incisor_m', 'muscle_length_m', 'muscle_tension_N',
            'muscle_active_N', 'constraint_force_N', 'target_p_m', 'target_quaternion', 'target_force_N',
            'position_error_m', 'orientation_error_rad', 'qp_iterations', 'held')


def library(task_name: str, options: dict[str, float]) -> TimeSeries:
    """The library run of the same task (the reference the graph must reproduce)."""
    return run_task(make_task(task_name, **options))


def assert_series_equal(graph: TimeSeries, library: TimeSeries, *, atol: float, rtol: float = 0.0) -> None:
    """Column-by-column comparison; the message names the first column that differs."""
    assert graph.n == library.n
    for column in COMPARED:
        np.testing.assert_allclose(graph[column], library[column], atol=atol, rtol=rtol, err_msg=column)
    assert graph.qp_status == library.qp_status


@pytest.fixture(scope='session')
def one_process(tmp_path_factory: pytest.TempPathFactory):
    """REST->OPEN (0.1 s) through the one-process graph."""
    return run_graph('rest_to_open', RunConfig(), tmp_path_factory.mktemp('one'), task_options=SHORT, timeout_s=120)


@pytest.fixture(scope='session')
def processes(tmp_path_factory: pytest.TempPathFactory):
    """REST->OPEN (0.1 s) with one process per node."""
    return run_graph('rest_to_open', RunConfig(), tmp_path_factory.mktemp('procs'), processes=True,
                     task_options=SHORT, timeout_s=180)
