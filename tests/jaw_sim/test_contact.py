"""jaw_sim.contact: compliant contact equals the exact solve when not redundant, and settles when redundant."""
from __future__ import annotations

import numpy as np

from jaw_sim.loads import PointLoad
from jaw_sim.model import ModelConfig, build_model
from jaw_sim.simulator import Simulator
from tests.support.model_options_cases import JAW_DEMO


def test_compliant_contact_matches_the_exact_solve_when_not_redundant():
    exact = ModelConfig(variant='intact', joint='unilateral')
    soft = ModelConfig(variant='intact', joint='unilateral', contact_compliance_per_kg=1e-6)
    a = np.zeros(build_model(exact).n_activations)
    s1, s2 = Simulator(build_model(exact)), Simulator(build_model(soft))
    for _ in range(300):
        r1, r2 = s1.step(a), s2.step(a)
    assert np.linalg.norm(r1.incisor_m - build_model(exact).body_points_m[0]) > 1e-3  # it fell open
    np.testing.assert_allclose(r2.incisor_m, r1.incisor_m, atol=1e-8)
    np.testing.assert_allclose(r2.constraint_force_N, r1.constraint_force_N, atol=1e-4)


def test_redundant_contacts_settle_in_static_equilibrium():
    """Jaw pressed up into both bite planes at IP: 8 contact rows, redundant; forces balance the load."""
    model = build_model(JAW_DEMO)
    up = PointLoad(model.body_points_m[model.point_index('lower_incisor')], np.array([0.0, 0.0, 4.0]))
    a = np.zeros(model.n_activations)
    sim = Simulator(model)
    for _ in range(300):
        rec = sim.step(a, [up])
    ev = sim.evaluate()
    one_sided = sim.unilateral
    assert np.all(rec.constraint_force_N[one_sided] >= -1e-9) and np.all(ev.violation_m[one_sided] > -1e-8)
    pressed = one_sided & (rec.constraint_force_N > 1e-6)
    assert pressed.sum() >= 2 and np.abs(ev.violation_m[pressed | ~one_sided]).max() < 1e-8  # on their planes
    normals = ev.G[:, :3]
    total = normals.T @ rec.constraint_force_N + up.force_N + ev.passive_wrench[:3]  # weight, passive muscles
    np.testing.assert_allclose(total, 0.0, atol=1e-4)  # nearly at rest: contact + load + passive = 0 (4 N load)
    assert np.linalg.norm(rec.twist[:3]) < 1e-6
