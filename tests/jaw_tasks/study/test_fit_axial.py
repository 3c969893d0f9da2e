"""The fit study with the axial scar: its rest length is a free parameter, bounds are checked against the patient."""
from __future__ import annotations

import pytest

from jaw_sim.errors import ConfigError
from jaw_tasks.core.calibration import FAILED_OBJECTIVE_PP
from jaw_tasks.study.fit import fit_spec, load_fit_spec

AXIAL = {'scar': 'axial', 'scar_rest_length_m': 0.01}
SPEC = {'study': 'axial', 'kind': 'fit', 'h_s': 0.005, 'patient': AXIAL,
        'parameters': {'scar_rest_length_m': [0.0, 0.06], 'scar_pre_stretch_m': [0.001, 0.03]}}


def test_rest_length_is_a_free_parameter_that_reaches_the_model() -> None:
    """Observations generated with a chosen rest length: the objective is 0 there and not at another length."""
    spec = fit_spec(SPEC)
    assert [p.name for p in spec.objective.parameters] == ['scar_rest_length_m', 'scar_pre_stretch_m']
    predict = spec.objective.predict
    observed = predict({'scar_rest_length_m': 0.03, 'scar_pre_stretch_m': 0.02}).rows(spec.objective.observed.names)
    objective = type(spec.objective)(spec.objective.parameters, observed, predict, spec.objective.columns)
    assert objective([0.03, 0.02]) == pytest.approx(0.0, abs=1e-9)
    other = objective([0.0, 0.02])
    assert 0.05 < other < FAILED_OBJECTIVE_PP  # a real, finite difference: L0 changes the hinge columns


@pytest.mark.parametrize(('change', 'needle'), [
    ({'patient': {}}, r'parameters.scar_rest_length_m: bound 0.0 is refused by the patient \(scar_rest_length_m: '
                      r'only the axial spring'),
    ({'parameters': {'scar_rest_length_m': [0.0, 0.1]}},
     r'parameters.scar_rest_length_m: bound 0.1 is refused by the patient \(.*allowed \[0.0, 0.06\]'),
    ({'patient': {'scar': 'axial', 'scar_rest_length_m': 0.0}, 'parameters': {'scar_pre_stretch_m': [0.0, 0.03]}},
     r'parameters.scar_pre_stretch_m: bound 0.0 is refused .* too short'),
    ({'parameters': {'scar_stiffness_N_per_m': [-5.0, 100.0]}},
     r'scar_stiffness_N_per_m: bound -5.0 is refused .*allowed \[0.0, 4000.0\]'),
])
def test_bounds_the_patient_refuses_are_refused_before_the_fit(change: dict, needle: str) -> None:
    with pytest.raises(ConfigError, match=needle):
        fit_spec({**SPEC, **change})


def test_shipped_axial_calibration_study_is_valid() -> None:
    spec = load_fit_spec('config/studies/calibrate_scar_axial.yaml')
    assert spec.objective.predict.base.scar == 'axial'
    assert {p.name for p in spec.objective.parameters} >= {'scar_rest_length_m', 'scar_damping_Ns_per_m'}
