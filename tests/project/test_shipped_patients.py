"""config/patients: each shipped patient is a calibration study's result, unedited, and loads as a run config."""
from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from jaw_tasks.app.commands_run import load_run_config
from tests.support.paths import REPO_ROOT

PATIENTS = sorted((REPO_ROOT / 'config' / 'patients').glob('*.yaml'))


def test_there_are_shipped_patients() -> None:
    assert {p.stem for p in PATIENTS} >= {'paper_calibrated', 'paper_calibrated_axial'}


@pytest.mark.parametrize('patient', PATIENTS, ids=lambda p: p.stem)
def test_a_shipped_patient_is_its_study_result(patient) -> None:
    results = [p for p in (REPO_ROOT / 'docs' / 'results').rglob(patient.name) if (p.parent / 'fit.json').exists()]
    assert len(results) == 1, f'{patient.name}: one study result in docs/results, found {results}'
    assert patient.read_text() == results[0].read_text()  # as the study wrote it
    fit = json.loads((results[0].parent / 'fit.json').read_text())
    model = yaml.safe_load(patient.read_text())['model']
    config = load_run_config(patient).model
    for name, value in fit['values'].items():
        field, _, index = name.partition('[')
        written = model[field][int(index[:-1])] if index else model[field]
        loaded = np.asarray(getattr(config, field), dtype=float)[int(index[:-1])] if index else getattr(config, field)
        assert written == value and float(loaded) == value, name
