"""The axial scar spring (``scar: axial``) in the model: Jacobians, equilibrium, fused path, configuration."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from jaw_sim.config import dataclass_from_mapping
from jaw_sim.errors import ConfigError, SimulationError
from jaw_sim.evaluation import Evaluator
from jaw_sim.fused import FusedSimulator
from jaw_sim.model import JawModel, ModelConfig, build_model, model_data, posture_data
from jaw_sim.rotations import exp_so3
from jaw_sim.simulator import Simulator
from jaw_sim.state import JawState
from jaw_tasks.app.commands_run import load_run_config
from jaw_tasks.core.calibration import patient_yaml
from jaw_tasks.core.loop import RunConfig, run_task
from jaw_tasks.core.postures import rest_posture
from jaw_tasks.core.tasks import make_task

AXIAL = ModelConfig(scar='axial', scar_rest_length_m=0.02)
TWIST = np.array([0.02, -0.03, 0.01, 0.8, -0.5, 0.3])
DIRECTION = np.asarray(model_data()['scar']['recommended_reimplementation']['anchor_offset_direction'])
DIRECTION = DIRECTION / np.linalg.norm(DIRECTION)


def state_at(name: str, model: JawModel, twist: np.ndarray = TWIST) -> JawState:
    p = posture_data()[name]
    return JawState.from_pose(np.array(p['R']), np.array(p['p_m']), model.com_body_m).with_twist(twist)


def perturbed(state: JawState, dx: np.ndarray) -> JawState:
    """State moved by the pose perturbation dx = (dc, dtheta): c + dc, exp([dtheta]x) R."""
    return state._replace(com_m=state.com_m + dx[:3], R=exp_so3(dx[3:]) @ state.R)


def central_difference(fun, step: float) -> np.ndarray:  # type: ignore[no-untyped-def]
    return np.array([(fun(step * d) - fun(-step * d)) / (2 * step) for d in np.eye(6)]).T


def scar_length_m(model: JawModel, state: JawState) -> float:
    point = state.com_m + state.R @ (model.scar_jaw_point_m[0] - model.com_body_m)
    return float(np.linalg.norm(model.scar_anchor_m[0] - point))


@pytest.mark.parametrize('config, posture', [
    (AXIAL, 'OPEN'),                                                                   # stretched 10 mm at IP
    (dataclasses.replace(AXIAL, scar_pre_stretch_m=0.0), 'IP'),                         # |d| = L0 at IP
    (dataclasses.replace(AXIAL, scar_rest_length_m=0.0005, scar_pre_stretch_m=0.0005), 'IP'),  # |d| = 1 mm
    (dataclasses.replace(AXIAL, scar_rest_length_m=0.06, scar_damping_Ns_per_m=20.0), 'DEV15'),  # compressed
])
def test_axial_scar_jacobians_match_finite_differences(config: ModelConfig, posture: str) -> None:
    """The scar's part of K and D (the model's minus the scarless model's, so that the muscles' passive
    kink at IP stays out of the differences) against central differences of its wrench."""
    model, bare = build_model(config), build_model(ModelConfig(scar='none'))
    with_scar, without = Evaluator(model), Evaluator(bare)
    state = state_at(posture, model)
    a, b = with_scar.evaluate(state, 1e-3), without.evaluate(state, 1e-3)
    K, D = a.K - b.K, a.D - b.D
    wrench = lambda s: with_scar.evaluate(s, 1e-3).passive_wrench - without.evaluate(s, 1e-3).passive_wrench  # noqa: E731
    K_fd = central_difference(lambda dx: wrench(perturbed(state, dx)), 1e-8)
    D_fd = central_difference(lambda du: wrench(state.with_twist(state.twist + du)), 1e-6)
    assert np.abs(K - K_fd).max() < 1e-6 * np.abs(K).max()
    assert np.abs(D - D_fd).max() < 1e-6 * np.abs(D).max()
    assert np.abs(K).max() > 20.0  # a tenth of the scar's 200 N/m: the scar's stiffness is exercised
    if posture == 'IP':
        length = scar_length_m(model, state)
        assert length == pytest.approx(config.scar_rest_length_m + config.scar_pre_stretch_m, abs=1e-15)
    else:  # the whole model's K and D as well, as tests/test_sim.py checks the other scars
        K_fd = central_difference(lambda dx: with_scar.evaluate(perturbed(state, dx), 1e-3).passive_wrench, 1e-7)
        assert np.abs(a.K - K_fd).max() < 1e-6 * np.abs(a.K).max()


def test_zero_rest_length_axial_scar_is_the_recommended_spring_to_rounding() -> None:
    """Undamped, L0 = 0 gives the recommended spring's force and stiffness (1e-12); damped, only D differs,
    by the recommended spring's damping across the line: J^T c (I - e e^T) J."""
    c = 4.0
    for damping in (0.0, c):
        # the set's 10 mm given explicitly: the anchor computed as the axial one is (the data's differs by 1e-17)
        rec = build_model(ModelConfig(scar_pre_stretch_m=0.01, scar_damping_Ns_per_m=damping))
        axial = build_model(ModelConfig(scar='axial', scar_rest_length_m=0.0, scar_damping_Ns_per_m=damping))
        assert np.array_equal(axial.scar_anchor_m, rec.scar_anchor_m)
        state = state_at('OPEN', rec, np.zeros(6) if damping else TWIST)
        a, b = Evaluator(rec).evaluate(state, 1e-3), Evaluator(axial).evaluate(state, 1e-3)
        for name in ('passive_wrench', 'K', 'scar_force_N'):
            x, y = getattr(a, name), getattr(b, name)
            assert np.abs(x - y).max() <= 1e-12 * np.abs(x).max(), name
        if damping:
            rho = state.R @ (rec.scar_jaw_point_m[0] - rec.com_body_m)
            point = state.com_m + rho
            e = (rec.scar_anchor_m[0] - point) / np.linalg.norm(rec.scar_anchor_m[0] - point)
            J = np.hstack([np.eye(3), -np.array([[0, -rho[2], rho[1]], [rho[2], 0, -rho[0]], [-rho[1], rho[0], 0]])])
            assert np.allclose(b.D - a.D, J.T @ (c * (np.eye(3) - np.outer(e, e))) @ J, rtol=0, atol=1e-12)
        else:
            assert np.abs(a.D - b.D).max() <= 1e-12 * np.abs(a.D).max()


def potential_energy_J(model: JawModel, config: ModelConfig, state: JawState) -> float:
    """Gravity + passive muscles + axial scar energy 1/2 k (l - L0)^2, from the model's numbers alone."""
    law = model.muscle_law
    jaw = state.com_m + (state.R @ (model.line_jaw_point_m - model.com_body_m).T).T
    length = np.linalg.norm(model.line_fixed_point_m - jaw, axis=1)
    span = law.max_length_m - law.opt_length_m
    stretch = np.clip(length - law.opt_length_m, 0, None)
    ramp = np.minimum(stretch, span)
    muscle = law.max_force_N * law.passive_fraction * (ramp ** 2 / (2 * span) + (stretch - ramp))
    scar = 0.5 * model.scar_stiffness_N_per_m[0] * (scar_length_m(model, state) - config.scar_rest_length_m) ** 2
    return float(-model.mass_kg * model.gravity_m_s2 @ state.com_m + muscle.sum() + scar)


def test_passive_equilibrium_with_the_axial_scar_is_stationary_in_its_energy() -> None:
    """REST settled by the dynamics is a constrained stationary point of an independently computed energy,
    and the rest length moves it (the axial spring is not the zero-rest-length one)."""
    model = build_model(AXIAL)
    rest = rest_posture(AXIAL)
    state = JawState.from_pose(rest.R, rest.p_m, model.com_body_m)
    gradient = central_difference(lambda dx: np.array([potential_energy_J(model, AXIAL, perturbed(state, dx))]),
                                  1e-7)[0]
    G = Evaluator(model).evaluate(state, 1e-3).G  # the bilateral TMJ surface and posterior wall
    tangent = gradient - G.T @ np.linalg.solve(G @ G.T, G @ gradient)
    assert np.linalg.norm(tangent) < 1e-6 * np.linalg.norm(gradient)
    assert np.linalg.norm(gradient) > 0.5  # N-sized: the constraints carry a real load
    recommended = rest_posture(ModelConfig())
    incisor = model.body_points_m[model.point_index('lower_incisor')]
    assert np.linalg.norm(rest.point_m(incisor) - recommended.point_m(incisor)) > 1e-4


def test_fused_run_with_the_axial_scar_equals_the_reference_bit_for_bit() -> None:
    config = dataclasses.replace(AXIAL, scar_damping_Ns_per_m=10.0)
    task = make_task('open_to_close', config, duration_s=0.15)
    reference = run_task(task, RunConfig(model=config, kernel='reference'))
    fused = run_task(task, RunConfig(model=config, kernel='fused'))
    for name, column in reference.columns.items():
        if name not in ('qp_solve_time_s', 'compute_time_s'):
            assert np.array_equal(fused[name], column), name
    assert np.abs(reference['scar_force_N']).max() > 1.0


@pytest.mark.parametrize('mapping, message', [
    ({'scar': 'axial'}, r"model.scar_rest_length_m: scar 'axial' needs a rest length, m, in \[0.0, 0.06\]"),
    ({'scar_rest_length_m': 0.01}, r'model.scar_rest_length_m: only the axial spring \(scar: axial\)'),
    ({'scar': 'repository', 'scar_rest_length_m': 0.01}, r'scar_rest_length_m: only the axial spring'),
    ({'scar': 'none', 'scar_rest_length_m': 0.01}, r'scar_rest_length_m: the model has no scar'),
    ({'scar': 'axial', 'scar_rest_length_m': 0.07},
     r'model.scar_rest_length_m: 0.07 is out of range; allowed \[0.0, 0.06\]'),
    ({'scar': 'axial', 'scar_rest_length_m': -0.001}, r'scar_rest_length_m: -0.001 is out of range'),
    ({'scar': 'axial', 'scar_rest_length_m': 0.0, 'scar_pre_stretch_m': 0.0005},
     r'scar_rest_length_m \+ scar_pre_stretch_m: 0.0005 m is too short; .* at least 0.001 m'),
    ({'scar': 'axial', 'scar_rest_length_m': 0.01, 'scar_pre_stretch_m': 0.04},
     r'scar_pre_stretch_m: 0.04 is out of range; allowed \[0.0, 0.03\]'),
    ({'scar': 'axial', 'scar_rest_length_m': 0.01, 'scar_jaw_point_m': [0.0, 0.2, 0.0]},
     r'scar_jaw_point_m\[1\]: 0.2 is out of range'),
])
def test_bad_axial_scar_values_name_the_field_and_range(mapping: dict, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        dataclass_from_mapping(ModelConfig, mapping, 'model')


def test_axial_scar_geometry_and_yaml_round_trip(tmp_path) -> None:  # type: ignore[no-untyped-def]
    patient = ModelConfig(scar='axial', scar_rest_length_m=0.015, scar_pre_stretch_m=0.012,
                          scar_jaw_point_m=(0.02, -0.03, 0.024), scar_stiffness_N_per_m=150.0,
                          scar_damping_Ns_per_m=8.0)
    model = build_model(patient)
    assert np.allclose(model.scar_anchor_m[0] - model.scar_jaw_point_m[0], 0.027 * DIRECTION, rtol=0, atol=1e-15)
    assert model.scar_rest_length_m.tolist() == [0.015] and model.scar_axial.tolist() == [True]
    ip = JawState.from_pose(np.eye(3), np.zeros(3), model.com_body_m)
    force = Evaluator(model).evaluate(ip, 1e-3).scar_force_N
    assert np.allclose(force, 150.0 * 0.012 * DIRECTION, rtol=1e-12)  # K x pre-stretch along the line at IP
    path = tmp_path / 'patient.yaml'
    path.write_text(patient_yaml(patient, 'axial scar patient'))
    loaded = load_run_config(path)
    assert loaded.model == patient
    state = state_at('OPEN', model)
    a, b = Evaluator(model).evaluate(state, 1e-3), Evaluator(build_model(loaded.model)).evaluate(state, 1e-3)
    assert np.array_equal(a.passive_wrench, b.passive_wrench) and np.array_equal(a.K, b.K)


def test_a_step_with_the_jaw_point_on_the_anchor_fails_and_says_so() -> None:
    """The axial line has no direction there: both step paths raise, neither steps on a guessed force."""
    model = build_model(AXIAL)
    on_anchor = JawState.from_pose(np.eye(3), model.scar_anchor_m[0] - model.scar_jaw_point_m[0], model.com_body_m)
    for simulator in (Simulator(model, 1e-3), FusedSimulator(model, 1e-3)):
        simulator.reset(on_anchor)
        with pytest.raises(SimulationError, match=r't = 0\.000000 s: .*(NaN|non-finite)'):
            simulator.step(np.zeros(model.n_activations))
