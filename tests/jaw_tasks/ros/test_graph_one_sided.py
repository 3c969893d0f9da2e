"""jaw_tasks.ros.graph with one-sided constraints: the graph equals the library loop; activation dynamics refused."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from jaw_inverse.settings import ControllerConfig
from jaw_tasks.app.commands_run import load_run_config
from jaw_tasks.core.errors import InputError
from jaw_tasks.core.loop import RunConfig, run_task
from jaw_tasks.core.tasks import make_task
from jaw_tasks.ros.graph import run_graph
from tests.support.paths import REPO_ROOT
from tests.support.ros_graph_cases import assert_series_equal

ONE_SIDED = load_run_config(REPO_ROOT / 'config' / 'one_sided.yaml')  # the shipped run configuration
RELEASE = {'duration_s': 0.45}  # clench_release in half time: released by 0.3 s, teeth apart after


def test_the_shipped_configuration_is_one_sided_in_plant_and_inverse() -> None:
    assert ONE_SIDED.model.joint == 'unilateral' and ONE_SIDED.model.bite_planes_unilateral
    assert ONE_SIDED.controller.unilateral_constraints == ('RTMJ', 'RPOST', 'RBITE')


@pytest.mark.ros
def test_one_sided_clench_release_in_the_graph_equals_the_library_loop(tmp_path: Path) -> None:
    run = run_graph('clench_release', ONE_SIDED, tmp_path, task_options=RELEASE, marker_rate_hz=0.0, timeout_s=180)
    assert run.exit_status == 0, run.errors
    reference = run_task(make_task('clench_release', ONE_SIDED.model, **RELEASE), ONE_SIDED)
    assert_series_equal(run.series, reference, atol=1e-9)
    for column in ('activation', 'constraint_force_N'):
        np.testing.assert_array_equal(run.series[column], reference[column], err_msg=column)
    bite = run.series['constraint_force_N'][:, run.series.constraint_names.index('RBITE')]
    assert bite.max() > 24.0 and np.all(bite[-100:] == 0.0)  # clenched, then the teeth apart


def test_activation_dynamics_is_refused_by_name_before_the_graph_starts(tmp_path: Path) -> None:
    config = RunConfig(kernel='fused', controller=ControllerConfig(activation_dynamics='first_order'))
    with pytest.raises(InputError, match=r"^controller\.activation_dynamics: 'first_order' runs in the library only"):
        run_graph('rest_to_open', config, tmp_path / 'run')
    assert not (tmp_path / 'run').exists()
