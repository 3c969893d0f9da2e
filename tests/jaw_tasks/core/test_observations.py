"""Observed hinge columns (the paper's Table 2), columns predicted by runs, and their comparison."""
from __future__ import annotations

import numpy as np
import pytest

from jaw_sim.model import ModelConfig
from jaw_tasks.core.errors import TaskError
from jaw_tasks.core.loop import RunConfig, run_task
from jaw_tasks.core.observations import (
    COLUMNS,
    column_fit,
    hinge_columns,
    load_hinge_observations,
)
from jaw_tasks.core.summary import summarize
from jaw_tasks.core.tasks import make_task


@pytest.fixture(scope='module')
def hinge_runs():
    config = RunConfig(h_s=0.005, model=ModelConfig(rest_posture='data'))
    return (run_task(make_task('rest_to_open', config.model), config),
            run_task(make_task('open_to_close', config.model), config))


def test_paper_table2_reads_as_fractions_and_newtons() -> None:
    obs = load_hinge_observations()
    assert obs.names == ('RPT', 'RSM', 'RDM', 'RMP', 'RSP', 'RIP', 'RDI', 'RMY')
    rdi = obs.names.index('RDI')
    np.testing.assert_allclose(obs.activation[rdi], [0.015, 0.202, 0.117, 0.231, 0.067])
    assert obs.force_N is not None
    np.testing.assert_allclose(obs.force_N[obs.names.index('RPT')], [1.8, 7.9, 0.3, 49.0, 30.4])


@pytest.mark.parametrize(('text', 'needle'), [
    ('columns: [REST, OPEN]\nactivation_pct: {RPT: [1, 2, 3, 4, 5]}', 'columns must be'),
    ('columns: [REST, peak_rest_to_open, OPEN, peak_open_to_close, CLOSE]\nactivation_pct: {RPT: [1, 2, 3, 4]}',
     'activation_pct.RPT: must be 5 finite numbers'),
    ('columns: [REST, peak_rest_to_open, OPEN, peak_open_to_close, CLOSE]\nactivation_pct: {RPT: [1, 2, 3, 4, 101]}',
     'outside the allowed range [0, 100]'),
    ('columns: [REST, peak_rest_to_open, OPEN, peak_open_to_close, CLOSE]\nactivation_pct: {RPT: [1, 2, .nan, 4, 5]}',
     'finite'),
    ('columns: [REST, peak_rest_to_open, OPEN, peak_open_to_close, CLOSE]\nactivation_pct: {RPT: [1, 2, 3, 4, 5]}\n'
     'force_N: {RDI: [1, 2, 3, 4, 5]}', 'force_N must name the muscles'),
    ('colums: []', 'unknown keys'),
])
def test_malformed_observations_are_refused_naming_the_field(tmp_path, text: str, needle: str) -> None:
    path = tmp_path / 'obs.yaml'
    path.write_text(text)
    with pytest.raises(TaskError, match=needle.replace('[', r'\[').replace(']', r'\]').replace('.', r'\.')):
        load_hinge_observations(path)


def test_predicted_columns_are_the_summary_start_peak_end(hinge_runs) -> None:
    r2o, o2c = hinge_runs
    columns = hinge_columns(r2o, o2c)
    s1, s2 = summarize(r2o)['muscles'], summarize(o2c)['muscles']
    for i, name in enumerate(columns.names):
        expected_pct = [s1[name]['start']['activation_pct'], s1[name]['peak']['activation_pct'],
                        s1[name]['end']['activation_pct'], s2[name]['peak']['activation_pct'],
                        s2[name]['end']['activation_pct']]
        np.testing.assert_allclose(100 * columns.activation[i], expected_pct, rtol=0, atol=1e-12)
        expected_N = [s1[name]['start']['force_N'], s1[name]['peak']['force_N'], s1[name]['end']['force_N'],
                      s2[name]['peak']['force_N'], s2[name]['end']['force_N']]
        np.testing.assert_allclose(columns.force_N[i], expected_N, rtol=0, atol=1e-12)


def test_data_rest_starts_the_movement_at_the_data_pose(hinge_runs) -> None:
    from jaw_sim.model import posture_data

    rest = posture_data()['REST']['rest_solutions']['paper_single_spring_recommended']
    r2o, _ = hinge_runs
    np.testing.assert_allclose(r2o.rotation(0), rest['R'], atol=1e-12)
    np.testing.assert_allclose(r2o['p_m'][0], rest['p_m'], atol=1e-12)
    softer = ModelConfig(scar_stiffness_N_per_m=50.0)
    equilibrium = run_task(make_task('rest_to_open', softer), RunConfig(h_s=0.005, model=softer))
    assert np.linalg.norm(equilibrium['p_m'][0] - np.asarray(rest['p_m'])) > 1e-4  # a softer scar rests elsewhere


def test_column_fit_is_zero_on_itself_and_measures_a_known_shift(hinge_runs) -> None:
    columns = hinge_columns(*hinge_runs)
    observed = columns.rows(('RPT', 'RSP', 'RDI', 'RMY'))
    same = column_fit(observed, columns)
    np.testing.assert_allclose(same.rms_pp, 0.0, atol=1e-12)
    np.testing.assert_allclose(same.cosine[observed.activation.any(axis=0)], 1.0, atol=1e-12)
    shifted = type(observed)(observed.names, np.clip(observed.activation + 0.02, 0, None))
    fit = column_fit(shifted, columns)
    np.testing.assert_allclose(fit.rms_pp, 2.0, atol=1e-9)  # every muscle 2 pp off in every column
    assert fit.objective(('REST', 'OPEN')) == pytest.approx(2.0)
    with pytest.raises(TaskError, match='hinge column'):
        fit.objective(('MIDWAY',))


def test_an_observed_muscle_the_model_lacks_is_refused(hinge_runs) -> None:
    columns = hinge_columns(*hinge_runs)
    observed = type(columns)(('RPT', 'XYZ'), np.zeros((2, len(COLUMNS))))
    with pytest.raises(TaskError, match=r"\['XYZ'\] not among"):
        column_fit(observed, columns)
