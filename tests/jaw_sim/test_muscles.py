"""jaw_sim.muscles: the Peck muscle law, optimal lengths at IP, maximum force per cross-section."""
from __future__ import annotations

import numpy as np
import pytest

from jaw_sim.model import ModelConfig, build_model, posture_data
from jaw_sim.simulator import Simulator
from tests.support.sim_cases import HEMI, posture_state

MOVING_OPEN = posture_state('OPEN', twist=[0.02, -0.03, 0.01, 0.8, -0.5, 0.3])


def HEMI_MUSCLES():  # reads like a constant
    from jaw_sim.model import model_data
    by_name = {m['name']: m for m in model_data()['muscles']}
    return [by_name[n] for n in HEMI.line_names]


def test_active_wrench_matches_the_muscle_law():
    """A a equals the sum over lines of Peck tension x line wrench, computed independently."""
    sim = Simulator(HEMI)
    ev = sim.evaluator.evaluate(MOVING_OPEN, sim.h_s)
    a = np.random.default_rng(1).uniform(0, 1, HEMI.n_activations)
    law = HEMI.muscle_law
    line_a = HEMI.activation_map @ a
    total = law.tension(line_a, ev.length_m, ev.rate_m_s)
    passive = law.tension(np.zeros_like(line_a), ev.length_m, ev.rate_m_s)
    np.testing.assert_allclose(ev.A @ a, ev.line_wrench @ (total - passive), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(ev.passive_tension_N, passive, rtol=1e-12, atol=1e-12)
    # Line geometry from first principles.
    points = MOVING_OPEN.point_m(HEMI.line_jaw_point_m, HEMI.com_body_m)
    np.testing.assert_allclose(ev.length_m, np.linalg.norm(HEMI.line_fixed_point_m - points, axis=1), rtol=1e-13)


@pytest.mark.parametrize('variant', ['hemi', 'intact'])
def test_muscles_at_optimal_length_and_no_passive_force_at_ip(variant):
    model = build_model(ModelConfig(variant=variant))
    ev = Simulator(model).evaluate()
    np.testing.assert_allclose(ev.length_m, model.muscle_law.opt_length_m, rtol=1e-14)
    np.testing.assert_allclose(ev.unit_active_N, model.muscle_law.max_force_N, rtol=1e-12)
    assert np.all(ev.passive_tension_N == 0.0)
    lengths = posture_data()['IP']['muscle_lengths_m']
    np.testing.assert_allclose(ev.length_m, [lengths[n] for n in model.line_names], rtol=1e-9)


def test_max_force_is_40_N_per_cm2_of_csa():
    csa = np.array([m['csa_mm2_equivalent'] for m in HEMI_MUSCLES()])
    np.testing.assert_allclose(HEMI.muscle_law.max_force_N, 0.4 * csa, rtol=1e-3)
