"""One-sided constraints and activation dynamics in the inverse: an independent QP solver, the forward
step's own contact resolution, contact opening at stated times, and forward replay of the excitations."""
from __future__ import annotations

import dataclasses
from functools import cache

import numpy as np
import pytest
import qpsolvers
import yaml

from jaw_inverse.activation import ActivationDynamics
from jaw_inverse.controller import TrackingController
from jaw_inverse.errors import ControllerConfigError
from jaw_inverse.extended import CONTACT_FORCE_MARGIN_N, ExtendedController, make_controller
from jaw_inverse.fused import FusedController
from jaw_inverse.qp.inequality import InequalityQP
from jaw_inverse.settings import ControllerConfig
from jaw_sim.config import dataclass_from_mapping
from jaw_sim.errors import ConfigError
from jaw_sim.fused import FusedSimulator
from jaw_sim.model import ModelConfig, build_model
from jaw_tasks.core.loop import Run, RunConfig, run_task
from jaw_tasks.core.tasks import make_task
from tests.support.paths import REPO_ROOT

HEMI_ONE_SIDED = ('RTMJ', 'RPOST', 'RBITE')
INTACT_ONE_SIDED = ('RTMJ', 'RPOST', 'LTMJ', 'LPOST')


def calibrated_axial() -> ModelConfig:
    """The shipped patient whose bilateral TMJ pulls in the IP clench (issue 27: -2.4 N)."""
    text = (REPO_ROOT / 'config' / 'patients' / 'paper_calibrated_axial.yaml').read_text()
    return dataclass_from_mapping(ModelConfig, yaml.safe_load(text)['model'])


def one_sided(model: ModelConfig) -> ModelConfig:
    """The same patient whose joints and bite plane push only (the plant)."""
    return dataclasses.replace(model, joint='unilateral', bite_planes_unilateral=True)


@cache
def stepped(task_name: str, variant: str, constraints: tuple[str, ...], dynamics: str = 'none') -> tuple:
    """Run a task step by step; returns the series and every step's (control result, plant forces)."""
    base = calibrated_axial() if variant == 'calibrated_axial' else ModelConfig(variant=variant)
    model = one_sided(base) if constraints else base
    task = make_task(task_name, model)
    run = Run(task, RunConfig(model=model, kernel='fused',
                              controller=ControllerConfig(solver='daqp', unilateral_constraints=constraints,
                                                          activation_dynamics=dynamics)))
    steps = []
    for _ in range(task.n_steps(run.config.h_s)):
        record, control = run.step()
        steps.append((control, record.constraint_force_N))
    return run.builder.build(), steps


def quadprog(problem: InequalityQP) -> np.ndarray:
    """The assembled QP solved by an independent solver (Goldfarb-Idnani dual active set)."""
    x = qpsolvers.solve_qp(problem.P, problem.q, G=-problem.C, h=-problem.c_lb, lb=problem.lb, ub=problem.ub,
                           solver='quadprog')
    assert x is not None
    return x


def test_the_bilateral_joint_pulls_in_the_calibrated_ip_clench():
    series, _ = stepped('clench_ip', 'calibrated_axial', ())
    rtmj = series['constraint_force_N'][:, series.constraint_names.index('RTMJ')]
    assert rtmj.min() < -2.0  # the paper's formulation lets the joint pull (-2.36 N)


def test_one_sided_qp_matches_an_independent_solver_of_the_assembled_problem():
    _, steps = stepped('clench_ip', 'calibrated_axial', HEMI_ONE_SIDED)
    checked = 0
    for control, _ in steps[::20]:
        assert isinstance(control.problem, InequalityQP)
        assert np.abs(control.activations - quadprog(control.problem)).max() < 1e-6
        checked += 1
    assert checked == 25


def test_a_target_that_needs_a_pulling_joint_is_met_with_compression_everywhere():
    series, steps = stepped('clench_ip', 'calibrated_axial', HEMI_ONE_SIDED)
    names = series.constraint_names
    margin = CONTACT_FORCE_MARGIN_N * (1 - 1e-9)
    for control, plant_N in steps:
        predicted = control.predicted_forces_N
        assert np.all((predicted == 0.0) | (predicted >= margin)), predicted  # open, or pushing
        assert np.abs(plant_N - predicted).max() < 1e-6  # the forward step resolves the same contact mode
    bite = series['constraint_force_N'][:, names.index('RBITE')]
    assert np.abs(bite[200:] - 25.0).max() < 1e-3  # the clench is still met: 25 N held
    assert series['position_error_m'].max() < 1e-6


def test_the_condyles_leave_the_posterior_walls_when_the_wide_opening_translates_them():
    series, steps = stepped('wide_open', 'intact', INTACT_ONE_SIDED)
    t, names, force = series['t_s'], series.constraint_names, series['constraint_force_N']
    for wall in ('RPOST', 'LPOST'):
        open_steps = np.flatnonzero(force[:, names.index(wall)] == 0.0)
        assert 0.400 <= t[open_steps[0]] <= 0.410  # the translating leg starts at 0.4 s
        assert np.all(np.diff(open_steps) == 1) and open_steps[-1] == len(t) - 1  # and stays open
    for joint in ('RTMJ', 'LTMJ'):  # the condyles slide down the eminences, in contact
        assert force[t >= 0.4, names.index(joint)].min() >= CONTACT_FORCE_MARGIN_N * (1 - 1e-9)
    error_m = np.linalg.norm(series['incisor_m'] - series['target_incisor_m'], axis=1)
    assert error_m.max() < 1e-3 and error_m[-1] < 1e-6


def test_bilateral_walls_pull_and_hold_the_wide_opening_back():
    series, _ = stepped('wide_open', 'intact', ())
    names, force = series.constraint_names, series['constraint_force_N']
    assert force[:, names.index('RPOST')].min() < -0.5
    assert np.linalg.norm(series['incisor_m'][-1] - series['target_incisor_m'][-1]) > 5e-3


def test_the_teeth_separate_after_the_clench_is_released():
    series, _ = stepped('clench_release', 'hemi', HEMI_ONE_SIDED)
    t, bite = series['t_s'], series['constraint_force_N'][:, series.constraint_names.index('RBITE')]
    assert np.abs(bite[(t > 0.2) & (t < 0.4)] - 25.0).max() < 1e-3
    opened = np.flatnonzero(bite == 0.0)
    after = opened[opened > 300]  # the release ends at 0.6 s, when the target starts to separate the teeth
    assert 0.590 <= t[after[0]] <= 0.610 and after[-1] == len(t) - 1 and np.all(np.diff(after) == 1)
    assert np.linalg.norm(series['incisor_m'] - series['target_incisor_m'], axis=1).max() < 1e-4
    bilateral, _ = stepped('clench_release', 'hemi', ())
    assert np.linalg.norm(bilateral['incisor_m'][-1] - bilateral['target_incisor_m'][-1]) > 1e-3  # held shut


def test_activations_follow_the_first_order_dynamics_of_the_excitations():
    series, _ = stepped('open_to_close', 'hemi', (), 'first_order')
    dynamics, h = ActivationDynamics(), 1e-3
    excitation, activation = series['excitation'], series['activation']
    assert np.all((excitation >= 0.0) & (excitation <= 1.0))
    replayed = dynamics.integrate(excitation, np.zeros(activation.shape[1]), h)
    assert np.abs(replayed - activation).max() < 1e-12
    rise = np.diff(activation, axis=0) / h
    assert rise.max() <= (1.0 / (0.5 * 0.015)) * (1 + 1e-9)  # never faster than u = 1 from rest allows
    instantaneous, _ = stepped('open_to_close', 'hemi', ())
    assert (np.diff(instantaneous['activation'], axis=0) / h).max() > 2.0 * rise.max()  # without: faster jumps


def test_forward_replay_of_the_recorded_excitations_reproduces_the_motion():
    series, _ = stepped('open_to_close', 'hemi', (), 'first_order')
    task = make_task('open_to_close')
    model = build_model(task.model_config(ModelConfig()))
    simulator = FusedSimulator(model, 1e-3, task.start.state(model))
    activations = ActivationDynamics().integrate(series['excitation'], np.zeros(model.n_activations), 1e-3)
    incisor = np.array([simulator.step(a).incisor_m for a in activations])  # open loop: no controller
    assert np.abs(incisor - series['incisor_m']).max() < 1e-9


def test_one_sided_and_activation_dynamics_together_keep_compression():
    series, steps = stepped('clench_ip', 'calibrated_axial', HEMI_ONE_SIDED, 'first_order')
    assert series['constraint_force_N'].min() >= 0.0
    assert all(np.abs(plant - control.predicted_forces_N).max() < 1e-6 for control, plant in steps)
    assert np.abs(series['constraint_force_N'][300:, series.constraint_names.index('RBITE')] - 25.0).max() < 0.05


def test_make_controller_picks_the_paper_controllers_without_extensions():
    model = build_model(ModelConfig())
    assert type(make_controller(model, 1e-3, ControllerConfig())) is FusedController
    assert type(make_controller(model, 1e-3, ControllerConfig(), fused=False)) is TrackingController
    assert type(make_controller(model, 1e-3, ControllerConfig(activation_dynamics='first_order'))) is ExtendedController


@pytest.mark.parametrize('cls', [TrackingController, FusedController])
def test_the_paper_controllers_refuse_the_extensions_by_name(cls):
    model = build_model(ModelConfig())
    with pytest.raises(ControllerConfigError, match='unilateral_constraints, activation_dynamics'):
        cls(model, 1e-3, ControllerConfig(unilateral_constraints=('RTMJ',), activation_dynamics='first_order'))


@pytest.mark.parametrize('solver', ['active_set', 'osqp', 'osqp_refined'])
def test_box_only_solvers_are_refused_for_one_sided_constraints(solver):
    with pytest.raises(ControllerConfigError, match=f"unilateral_constraints: .*'daqp' only; '{solver}'"):
        ExtendedController(build_model(ModelConfig()), 1e-3, ControllerConfig(unilateral_constraints=('RPOST',),
                                                                               solver=solver))


def test_unknown_one_sided_constraint_and_the_compiled_loop_are_refused_by_name():
    with pytest.raises(ControllerConfigError, match=r'unilateral_constraints\[1\]: .RBITES.'):
        ControllerConfig(unilateral_constraints=('RTMJ', 'RBITES'))
    with pytest.raises(ConfigError, match=r'controller\.activation_dynamics'):
        RunConfig(kernel='compiled',
                  controller=ControllerConfig(solver='active_set', activation_dynamics='first_order'))


def test_activation_dynamics_with_a_box_solver_runs_in_the_library():
    task = make_task('rest_to_open')
    series = run_task(task, RunConfig(kernel='fused', controller=ControllerConfig(activation_dynamics='first_order',
                                                                  solver='active_set')))
    error_m = np.linalg.norm(series['incisor_m'] - series['target_incisor_m'], axis=1)
    assert error_m.max() < 1e-3 and 'excitation' in series.columns  # 0.68 mm: the activations lag
