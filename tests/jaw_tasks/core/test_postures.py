"""jaw_tasks.core.postures: REST is the zero-activation equilibrium of the data, depends on the scar, is cached."""
from __future__ import annotations

import numpy as np
import pytest

from jaw_sim.model import ModelConfig, build_model, posture_data
from jaw_sim.rotations import log_so3
from jaw_sim.simulator import Simulator
from jaw_tasks.core.postures import _rest_by_steps, posture, rest_posture


def test_rest_is_the_zero_activation_equilibrium_and_matches_the_data():
    rest = posture('REST')
    data = posture_data()['REST']['rest_solutions']['paper_single_spring_recommended']
    incisor_b = np.array(posture_data()['IP']['lower_incisor_m'])
    assert np.linalg.norm(rest.point_m(incisor_b) - np.array(data['lower_incisor_m'])) < 1e-6
    assert np.linalg.norm(log_so3(np.array(data['R']).T @ rest.R)) < 1e-5


def test_rest_depends_on_the_scar_model():
    no_scar = posture('REST', ModelConfig(scar='none'))
    data = posture_data()['REST']['rest_solutions']['no_scar']
    incisor_b = np.array(posture_data()['IP']['lower_incisor_m'])
    assert np.linalg.norm(no_scar.point_m(incisor_b) - np.array(data['lower_incisor_m'])) < 0.5e-3


@pytest.mark.parametrize('config', [ModelConfig(), ModelConfig(scar='none'), ModelConfig(joint='unilateral')],
                         ids=['paper', 'no_scar', 'unilateral_joint'])
def test_compiled_settling_reaches_the_reference_settling_equilibrium(config: ModelConfig) -> None:
    """The compiled two-stage settling and reference steps at 1 ms come to the same rest, and it is at rest."""
    model = build_model(config)
    fast, reference = rest_posture(config), _rest_by_steps(model, 1e-3, 30.0)
    assert np.linalg.norm(log_so3(reference.R.T @ fast.R)) < 1e-10
    assert np.linalg.norm(fast.p_m - reference.p_m) < 1e-11
    # A static equilibrium: a reference step from it at rest stays at rest.
    sim = Simulator(model, 1e-3, fast.state(model))
    sim.step(np.zeros(model.n_activations))
    assert np.linalg.norm(sim.state.twist) < 1e-8


def test_rest_is_cached_per_model_configuration() -> None:
    config = ModelConfig(scar_stiffness_N_per_m=150.0)
    first = rest_posture(config)
    assert rest_posture(ModelConfig(scar_stiffness_N_per_m=150.0)) is first  # an equal configuration: the cached one
    fresh = rest_posture.__wrapped__(config)  # built again, not cached
    assert np.array_equal(fresh.R, first.R) and np.array_equal(fresh.p_m, first.p_m)
    stiffer = rest_posture(ModelConfig(scar_stiffness_N_per_m=300.0))  # a changed configuration: its own rest
    assert np.linalg.norm(stiffer.p_m - first.p_m) > 1e-5
    assert np.array_equal(rest_posture(config).p_m, first.p_m)  # and the first is still its own
