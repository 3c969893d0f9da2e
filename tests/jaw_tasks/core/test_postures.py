"""jaw_tasks.core.postures: REST is the zero-activation equilibrium of the data, and depends on the scar."""
from __future__ import annotations

import numpy as np

from jaw_sim.model import ModelConfig, posture_data
from jaw_sim.rotations import log_so3
from jaw_tasks.core.postures import posture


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
