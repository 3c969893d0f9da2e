"""jaw_tasks.analysis.series: a time series from a bag equals the library series; incomplete bags refused."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from jaw_sim.model import ModelConfig, build_model
from jaw_tasks.analysis.series import series_cut_at_end, series_from_bag
from jaw_tasks.core.errors import BagError
from jaw_tasks.core.tasks import make_task
from tests.support.report_cases import (
    EXACT,
    LibraryRun,
    record_library_run,
)

#: Columns a bag carries; the others (active tension, scar force) are NaN in a bag's series.
SHARED_COLUMNS = ('t_s', 'p_m', 'twist', 'incisor_m', 'target_p_m', 'target_incisor_m', 'activation',
                  'muscle_length_m', 'muscle_tension_N', 'constraint_force_N', 'target_force_N',
                  'position_error_m', 'orientation_error_rad', 'qp_iterations', 'qp_solve_time_s',
                  'compute_time_s', 'held')


#: Columns evaluated from the model at the recorded states when series_from_bag is given the model.
MODEL_COLUMNS = ('muscle_active_N', 'scar_force_N')


def _same_rotation(q1: np.ndarray, q2: np.ndarray) -> float:
    """Largest |q1 - q2| up to the sign of each quaternion."""
    return float(np.minimum(np.abs(q1 - q2).max(axis=1), np.abs(q1 + q2).max(axis=1)).max())


@pytest.mark.parametrize('name', ['open_to_close', 'clench_dev15'])
def test_series_from_bag_equals_the_library_series(runs: dict[str, LibraryRun], name: str) -> None:
    run = runs[name]
    bag = series_from_bag(run.bag)
    lib = run.series
    assert bag.n == lib.n
    assert (bag.activation_names, bag.line_names, bag.constraint_names) == (
        lib.activation_names, lib.line_names, lib.constraint_names)
    for column in SHARED_COLUMNS:
        np.testing.assert_allclose(bag[column], lib[column], rtol=0, atol=EXACT, err_msg=column)
    assert _same_rotation(bag['quaternion'], lib['quaternion']) < EXACT
    assert _same_rotation(bag['target_quaternion'], lib['target_quaternion']) < EXACT
    assert bag.qp_status == lib.qp_status
    for column in MODEL_COLUMNS:
        assert np.isnan(bag[column]).all()
    with_model = series_from_bag(run.bag, build_model(run.task.model_config(ModelConfig())), h_s=1e-3)
    for column in SHARED_COLUMNS + MODEL_COLUMNS:
        np.testing.assert_allclose(with_model[column], lib[column], rtol=0, atol=EXACT, err_msg=column)


def test_series_from_bag_names_the_file_of_a_bag_missing_a_step(tmp_path: Path) -> None:
    run = record_library_run(make_task('clench_ip', duration_s=0.02, force_ramp_s=0.01), tmp_path / 'gap',
                             skip={'/jaw/muscles': 7})
    with pytest.raises(BagError, match=r'gap.*/jaw/muscles at t = 0\.007000 s'):
        series_from_bag(run.bag)
    partial = series_from_bag(run.bag, complete_steps_only=True)
    kept = np.flatnonzero(np.abs(run.series['t_s'] - 0.007) > 1e-9)
    assert partial.n == run.series.n - 1 == len(kept)
    np.testing.assert_allclose(partial['muscle_tension_N'], run.series['muscle_tension_N'][kept], atol=EXACT)


def test_a_run_cut_in_its_last_step_gives_its_complete_steps_and_the_count_cut(tmp_path: Path) -> None:
    """Issue 25 item 12: the activations of the last step recorded, its muscles not (killed mid-step)."""
    task = make_task('clench_ip', duration_s=0.02, force_ramp_s=0.01)
    cut = record_library_run(task, tmp_path / 'cut', skip={'/jaw/muscles': 19})
    series, n_cut = series_cut_at_end(cut.bag)
    assert (series.n, n_cut) == (19, 1) and cut.series.n == 20
    np.testing.assert_allclose(series['muscle_tension_N'], cut.series['muscle_tension_N'][:19], rtol=0, atol=EXACT)
    whole, none_cut = series_cut_at_end(record_library_run(task, tmp_path / 'whole').bag)
    assert (whole.n, none_cut) == (20, 0)
    gap = record_library_run(task, tmp_path / 'gap', skip={'/jaw/muscles': 7})
    with pytest.raises(BagError, match=r'/jaw/muscles at t = 0\.007000 s'):  # a gap inside the run stays an error
        series_cut_at_end(gap.bag)


def test_a_clench_bag_without_force_targets_is_refused(tmp_path: Path) -> None:
    run = record_library_run(make_task('clench_ip', duration_s=0.02, force_ramp_s=0.01), tmp_path / 'noforce',
                             force_targets=False)
    with pytest.raises(BagError, match=r'noforce.*no messages on /jaw/target_constraint_forces, but a bite plane'):
        series_from_bag(run.bag)
