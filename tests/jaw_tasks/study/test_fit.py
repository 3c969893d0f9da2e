"""The ``fit`` study kind: spec validation, a tiny fit on a real Dask cluster equal to the serial fit."""
from __future__ import annotations

import json

import pytest
import yaml

from jaw_sim.config import dataclass_from_mapping
from jaw_sim.errors import ConfigError
from jaw_tasks.core.calibration import fit
from jaw_tasks.core.loop import RunConfig
from jaw_tasks.study.fit import dask_map, fit_spec, load_fit_spec, run_fit_study
from jaw_tasks.study.runner import dask_client

TINY = {'study': 'tiny', 'kind': 'fit', 'seed': 2, 'h_s': 0.005, 'parameters': {'scar_stiffness_N_per_m': [20, 400]},
        'budget': {'generations': 1, 'population': 3, 'polish_evaluations': 0}, 'profile': {'steps': [0.1]},
        'result': 'tiny_calibrated'}


def test_shipped_calibration_study_is_valid() -> None:
    spec = load_fit_spec('config/studies/calibrate_scar.yaml')
    assert len(spec.objective.parameters) == 6
    assert spec.objective.predict.run.h_s == 0.001
    assert spec.leave_one_out and spec.result == 'paper_calibrated'


@pytest.mark.parametrize(('change', 'needle'), [
    ({'parameters': {'scar_stifness_N_per_m': [0, 1]}}, 'not a ModelConfig field'),
    ({'parameters': {'scar_stiffness_N_per_m': []}}, r'\[lower, upper\]'),
    ({'parameters': {'scar_stiffness_N_per_m': [5, 5]}}, 'lower < upper'),
    ({'parameters': {}}, '1 to 6 entries'),
    ({'columns': ['REST', 'MIDWAY']}, 'columns\\[1\\]'),
    ({'observations': 'no_such_file.yaml'}, 'neither paper_table2 nor an existing file'),
    ({'budget': {'generations': 0}}, 'budget.generations: an integer in \\[1, 200\\]'),
    ({'budget': {'epochs': 3}}, 'budget.epochs: unknown key'),
    ({'patient': {'scar': 'sutured'}}, 'scar'),
    ({'seed': -1}, 'seed'),
    ({'kind': 'runs'}, 'kind'),
    ({'target': 1}, 'spec.target: unknown key'),
])
def test_bad_fit_specs_name_the_field(change: dict, needle: str) -> None:
    with pytest.raises(ConfigError, match=needle):
        fit_spec({**TINY, **change}, 'spec')


def test_an_objective_naming_an_unknown_muscle_is_refused(tmp_path) -> None:
    obs = tmp_path / 'obs.yaml'
    obs.write_text('columns: [REST, peak_rest_to_open, OPEN, peak_open_to_close, CLOSE]\n'
                   'activation_pct: {RXX: [1, 2, 3, 4, 5]}\n')
    spec = fit_spec({**TINY, 'observations': str(obs)}, 'spec')
    value, message = spec.objective.evaluate([100.0])
    assert "['RXX'] not among" in message and value >= 1000.0


def test_fit_on_a_dask_cluster_equals_the_serial_fit_and_writes_the_patient(tmp_path) -> None:
    spec = fit_spec(TINY, 'spec')
    serial = fit(spec.objective, seed=spec.seed, max_generations=1, population=3, polish_evaluations=0,
                 profile_steps=(0.1,))
    client, cluster = dask_client(None, 2)
    try:
        result = run_fit_study(spec, tmp_path / 'fit', dask_map(client), log=lambda _: None)
    finally:
        client.close()
        cluster.close()
    assert result.values == serial.values and result.objective_pp == serial.objective_pp
    report = json.loads((tmp_path / 'fit' / 'fit.json').read_text())
    assert report['values'] == serial.values
    assert set(report['per_column']) == {'REST', 'peak_rest_to_open', 'OPEN', 'peak_open_to_close', 'CLOSE'}
    patient = dataclass_from_mapping(RunConfig, yaml.safe_load((tmp_path / 'fit' / 'tiny_calibrated.yaml').read_text()))
    assert patient.model.rest_posture == 'data'
    assert patient.model.scar_stiffness_N_per_m == serial.values['scar_stiffness_N_per_m']
    with pytest.raises(Exception, match='holds a fit already'):
        run_fit_study(spec, tmp_path / 'fit', map, log=lambda _: None)


def test_fit_report_shows_values_columns_and_predictions(tmp_path) -> None:
    """A fit with predictions: the report's tables carry the numbers of fit.json."""
    from jaw_tasks.study.fit_report import write_fit_report

    spec = fit_spec({**TINY, 'predict': True, 'budget': {'generations': 1, 'population': 2, 'polish_evaluations': 0}},
                    'spec')
    run_fit_study(spec, tmp_path, map, log=lambda _: None)
    report = json.loads((tmp_path / 'fit.json').read_text())
    capacity = report['predictions']['tiny_calibrated']['capacity:clench_dev15']
    assert capacity['capacity_N'] > 0 and capacity['trials'] > 1
    assert set(report['predictions']) == {'uncalibrated', 'tiny_calibrated'}
    markdown = write_fit_report(tmp_path).read_text()
    assert f'{report["values"]["scar_stiffness_N_per_m"]:.6g}' in markdown
    assert f'| clench_dev15 | {report["predictions"]["uncalibrated"]["capacity:clench_dev15"]["capacity_N"]:.1f} |' \
        in markdown
    rdi_open = report['columns_pct']['observed']['RDI'][2]
    assert rdi_open == pytest.approx(11.7)
    assert f'| RDI | {rdi_open:.1f} |' in markdown
    assert (tmp_path / 'profiles.png').stat().st_size > 1000
    row = next(line for line in markdown.splitlines() if line.startswith('| scar_stiffness_N_per_m |'))
    cells = [cell.strip() for cell in row.strip('|').split('|')[2:4]]
    profile = report['profiles']['scar_stiffness_N_per_m']
    for cell, value, end, beyond in zip(cells, profile['interval'], profile['interval_ends'], ('≤', '≥')):
        assert cell == {'crossed': f'{value:.6g}', 'bound': f'{value:.6g} (bound)',
                        'probe_end': f'{beyond} {value:.6g}'}[end], (cell, end)
