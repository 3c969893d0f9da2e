"""jaw_sim.simulator: drift, settling, affine response, convergence in h, momentum, energy, symmetry."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from jaw_sim.errors import SimulationError
from jaw_sim.model import ModelConfig, build_model, posture_data
from jaw_sim.muscles import MuscleLaw
from jaw_sim.rotations import log_so3
from jaw_sim.simulator import Simulator
from jaw_sim.state import JawState
from tests.support.sim_cases import HEMI, posture_state


def kicked_dev10(h_s: float = 1e-3) -> Simulator:
    """DEV10 with the bite plane, kicked to a constraint-consistent 1 rad/s."""
    model = build_model(ModelConfig(bite_planes=('RBITE',)))
    sim = Simulator(model, h_s)
    sim.reset(posture_state('DEV10', model))
    kick = sim.linearize().velocity(np.zeros(model.n_activations))
    sim.reset(sim.state.with_twist(kick / np.linalg.norm(kick[3:])))
    return sim


def worst_violation(sim: Simulator, activation: float, duration_s: float) -> tuple[float, float]:
    worst, fastest = 0.0, 0.0
    a = np.full(sim.model.n_activations, activation)
    for _ in range(round(duration_s / sim.h_s)):
        record = sim.step(a)
        worst = max(worst, np.abs(record.constraint_violation_m).max())
        fastest = max(fastest, np.linalg.norm(record.twist[3:]))
    return worst, fastest


def free_body(model):
    """The model's rigid body alone: no muscles, scar, constraints, damping or gravity."""
    empty = np.zeros(0)
    return dataclasses.replace(
        model, constraints=(), line_names=(), activation_map=np.zeros((0, model.n_activations)),
        line_jaw_point_m=np.zeros((0, 3)), line_fixed_point_m=np.zeros((0, 3)),
        muscle_law=MuscleLaw(empty, empty, empty, empty, empty, empty), scar_jaw_point_m=np.zeros((0, 3)),
        scar_anchor_m=np.zeros((0, 3)), scar_stiffness_N_per_m=empty, scar_damping_Ns_per_m=empty,
        scar_rest_length_m=empty, scar_axial=np.zeros(0, dtype=bool),
        frame_damping_Ns_per_m=0.0, frame_damping_Nms_per_rad=0.0, gravity_m_s2=np.zeros(3))


def mechanical_energy(model, record) -> float:
    """Kinetic + gravitational + passive-muscle + scar energy (J) at the start of a step."""
    law = model.muscle_law
    state_v, state_w = record.twist[:3], record.twist[3:]
    inertia = record.R @ model.inertia_com_kg_m2 @ record.R.T
    kinetic = 0.5 * model.mass_kg * state_v @ state_v + 0.5 * state_w @ inertia @ state_w
    gravity = -model.mass_kg * model.gravity_m_s2 @ record.com_m
    span = law.max_length_m - law.opt_length_m
    stretch = np.clip(record.muscle_length_m - law.opt_length_m, 0, None)
    ramp = np.minimum(stretch, span)
    muscle = law.max_force_N * law.passive_fraction * (ramp ** 2 / (2 * span) + (stretch - ramp))
    scar_points = model.com_body_m * 0 + (record.R @ (model.scar_jaw_point_m - model.com_body_m).T).T + record.com_m
    scar = 0.5 * model.scar_stiffness_N_per_m @ np.sum((model.scar_anchor_m - scar_points) ** 2, axis=1)
    return float(kinetic + gravity + muscle.sum() + scar)


def test_constraint_violation_stays_below_a_micrometre_over_1_s_of_free_motion():
    worst, fastest = worst_violation(kicked_dev10(), 0.0, 1.0)
    assert fastest > 0.99  # it did move
    assert worst < 1e-8  # the spec asks for 1e-6 m; the drift correction does much better


def test_constraint_violation_is_third_order_in_h_in_violent_motion():
    """All muscles at 20 % spin the jaw at ~40 rad/s about its free axes: drift stays bounded."""
    coarse, fastest = worst_violation(kicked_dev10(1e-3), 0.2, 0.1)
    fine, _ = worst_violation(kicked_dev10(5e-4), 0.2, 0.1)
    assert fastest > 30.0
    assert coarse < 5e-6
    assert coarse / fine > 5.0  # ~8 for third order


def test_zero_activation_settles_to_the_data_rest_posture():
    sim = Simulator(HEMI)
    a = np.zeros(HEMI.n_activations)
    for _ in range(4000):
        record = sim.step(a)
    rest = posture_data()['REST']['rest_solutions']['paper_single_spring_recommended']
    incisor_error = np.linalg.norm(record.incisor_m - np.array(rest['lower_incisor_m']))
    angle_error = np.linalg.norm(log_so3(np.array(rest['R']).T @ record.R))
    assert incisor_error < 0.5e-3
    assert np.degrees(angle_error) < 0.5
    # It left IP: about 10 mm of incisor travel came out of the dynamics.
    assert np.linalg.norm(record.incisor_m - np.array(posture_data()['IP']['lower_incisor_m'])) > 8e-3
    # The paper's bilateral posterior wall pulls at REST (data README section 5).
    forces = dict(zip(sim.constraint_names, record.constraint_force_N))
    assert forces['RPOST'] < 0 < forces['RTMJ']


def test_step_equals_its_affine_linearisation():
    model = build_model(ModelConfig(bite_planes=('RBITE',)))
    rng = np.random.default_rng(7)
    for _ in range(5):
        sim = Simulator(model, state=posture_state('DEV15', model, twist=rng.normal(0, 0.05, 6)))
        lin = sim.linearize()
        a = rng.uniform(0, 1, model.n_activations)
        record = sim.step(a)
        np.testing.assert_allclose(sim.state.twist, lin.velocity(a), rtol=0, atol=1e-10)
        np.testing.assert_allclose(record.constraint_force_N * sim.h_s, lin.impulses(a), rtol=0, atol=1e-10)


def test_first_order_convergence_in_h():
    model = HEMI
    a = np.full(model.n_activations, 0.05)

    def incisor_after(h: float, t_end: float = 0.2) -> np.ndarray:
        sim = Simulator(model, h)
        sim.reset(posture_state('OPEN', model))
        for _ in range(round(t_end / h)):
            sim.step(a)
        return sim.state.point_m(model.body_points_m[0], model.com_body_m)

    reference = incisor_after(1e-4)
    errors = [np.linalg.norm(incisor_after(h) - reference) for h in (4e-3, 2e-3, 1e-3)]
    ratios = [errors[0] / errors[1], errors[1] / errors[2]]
    assert all(1.6 < r < 2.6 for r in ratios), (errors, ratios)


def test_torque_free_body_keeps_its_momentum():
    model = free_body(HEMI)

    def momenta(state):
        inertia = state.R @ model.inertia_com_kg_m2 @ state.R.T
        ang = inertia @ state.omega_rad_s + model.mass_kg * np.cross(state.com_m, state.v_m_s)
        w = state.omega_rad_s
        kinetic = 0.5 * model.mass_kg * state.v_m_s @ state.v_m_s + 0.5 * w @ inertia @ w
        return model.mass_kg * state.v_m_s, ang, kinetic

    drifts = []
    for h in (1e-3, 5e-4):
        start = JawState(np.eye(3), model.com_body_m.copy(), np.array([0.01, -0.02, 0.03]), np.array([3.0, -5.0, 4.0]))
        sim = Simulator(model, h, start)
        p0, l0, e0 = momenta(start)
        for _ in range(round(1.0 / h)):
            sim.step(np.zeros(model.n_activations))
        p1, l1, e1 = momenta(sim.state)
        np.testing.assert_allclose(p1, p0, rtol=1e-14, atol=0)  # linear momentum: exact
        assert e1 <= e0  # the semi-implicit step never adds energy
        drifts.append(np.linalg.norm(l1 - l0) / np.linalg.norm(l0))
    # Angular momentum: first-order drift (a fast 7 rad/s spin: < 1 % over 1 s at 1 ms).
    assert drifts[0] < 1e-2
    assert 1.6 < drifts[0] / drifts[1] < 2.4


def test_released_jaw_loses_energy_monotonically():
    sim = Simulator(HEMI)
    sim.reset(posture_state('OPEN'))
    energies = [mechanical_energy(HEMI, sim.step(np.zeros(HEMI.n_activations))) for _ in range(1500)]
    increases = np.diff(energies)
    assert increases.max() < 1e-9
    assert energies[0] - energies[-1] > 1e-3  # it fell and dissipated


def test_intact_model_stays_symmetric():
    model = build_model(ModelConfig(variant='intact'))
    assert len(model.activation_names) == 22 and model.constraint_names == ('RTMJ', 'RPOST', 'LTMJ', 'LPOST')
    sim = Simulator(model)
    a = np.zeros(model.n_activations)
    right, left = model.activation_names.index('RMT'), model.activation_names.index('LMT')
    a[[right, left]] = 0.2
    for _ in range(300):
        record = sim.step(a)
    assert abs(record.incisor_m[0]) < 1e-9
    assert np.linalg.norm(record.incisor_m - posture_data()['IP']['lower_incisor_m']) > 1e-4


def test_activations_are_checked():
    sim = Simulator(HEMI)
    with pytest.raises(SimulationError, match=r'activations\[RAT\] = nan is outside \[0, 1\]'):
        sim.step(np.r_[np.nan, np.zeros(12)])
    with pytest.raises(SimulationError, match=r'activations\[RSP\] = 1.5 is outside'):
        sim.step(np.r_[np.zeros(6), 1.5, np.zeros(6)])
    with pytest.raises(SimulationError, match=r'expected shape \(13,\)'):
        sim.step(np.zeros(12))


def test_unilateral_joint_lets_the_condyle_leave_the_posterior_wall():
    """At the bilateral REST the posterior wall pulls; made unilateral, it lets go and never pushes in."""
    model = build_model(ModelConfig(joint='unilateral'))
    sim = Simulator(model)
    a = np.zeros(model.n_activations)
    violations, forces = [], []
    for _ in range(3000):
        record = sim.step(a)
        violations.append(record.constraint_violation_m)
        forces.append(record.constraint_force_N)
    violations, forces = np.array(violations), np.array(forces)
    post = model.constraint_names.index('RPOST')
    assert forces.min() >= 0.0  # unilateral constraints only push
    assert violations.min() > -1e-6  # and are not penetrated
    assert violations[-1, post] > 1e-4  # the condyle moved forward off the wall
    assert forces[-1, post] == 0.0
