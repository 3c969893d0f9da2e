"""jaw_sim.loads: point-load Jacobians against finite differences, gravity cancelled by a load, bad loads."""
from __future__ import annotations

import numpy as np
import pytest

from jaw_sim.errors import SimulationError
from jaw_sim.loads import PointLoad, load_wrench
from jaw_sim.model import ModelConfig, build_model
from jaw_sim.simulator import Simulator
from jaw_sim.so3_kernels import exp_so3
from jaw_sim.state import JawState


def test_point_load_jacobian_matches_finite_differences():
    model = build_model(ModelConfig(variant='intact'))
    R = exp_so3(np.array([0.2, -0.1, 0.05]))
    state = JawState(R, np.array([0.001, 0.01, 0.03]), np.zeros(3), np.zeros(3))
    loads = [PointLoad(np.array([0.0, -0.048, 0.042]), np.array([0.3, -1.0, 4.0])),
             PointLoad(np.array([-0.05, 0.03, 0.08]), np.array([-2.0, 0.5, 0.0]))]
    _, K = load_wrench(state, model.com_body_m, loads)
    eps = 1e-6
    numeric = np.zeros((6, 6))
    for j in range(6):
        d = np.zeros(6)
        d[j] = eps
        plus = state._replace(com_m=state.com_m + d[:3], R=exp_so3(d[3:]) @ state.R)
        minus = state._replace(com_m=state.com_m - d[:3], R=exp_so3(-d[3:]) @ state.R)
        numeric[:, j] = (load_wrench(plus, model.com_body_m, loads)[0]
                         - load_wrench(minus, model.com_body_m, loads)[0]) / (2 * eps)
    np.testing.assert_allclose(K, numeric, atol=1e-8)
    assert np.abs(K[3:, 3:]).max() > 0.1  # not trivially zero


def test_load_at_the_com_cancelling_gravity_equals_no_gravity():
    with_gravity = build_model(ModelConfig(variant='intact'))
    without = build_model(ModelConfig(variant='intact', gravity=False))
    a = np.zeros(with_gravity.n_activations)
    a[with_gravity.activation_names.index('RDI')] = 0.3
    lift = PointLoad(with_gravity.com_body_m, -with_gravity.mass_kg * with_gravity.gravity_m_s2)
    s1, s2 = Simulator(with_gravity), Simulator(without)
    for _ in range(200):
        r1, r2 = s1.step(a, [lift]), s2.step(a)
    np.testing.assert_allclose(r1.incisor_m, r2.incisor_m, atol=1e-12)
    assert np.linalg.norm(r2.incisor_m - without.body_points_m[0]) > 1e-3  # it did move


def test_bad_load_is_refused():
    sim = Simulator(build_model(ModelConfig(variant='intact')))
    with pytest.raises(SimulationError, match=r'loads\[0\]'):
        sim.step(np.zeros(sim.model.n_activations), [PointLoad(np.zeros(3), np.array([np.nan, 0.0, 0.0]))])
