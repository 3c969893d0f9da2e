"""jaw_inverse.fused: the one-call controller problem and the fused closed loop against the reference path."""
from __future__ import annotations

from functools import cache

import numpy as np
import pytest
import scipy.linalg
from scipy.optimize import lsq_linear

from jaw_inverse.controller import TrackingController
from jaw_inverse.fused import FusedController
from jaw_inverse.qp.registry import make_solver
from jaw_inverse.settings import ControllerConfig
from jaw_inverse.targets import PointTarget, StepTarget
from jaw_sim.model import ModelConfig, build_model
from jaw_sim.simulator import Simulator
from jaw_tasks.core.loop import Run, RunConfig, run_task
from jaw_tasks.core.tasks import make_task
from tests.support.fused_cases import TASKS

WALL_CLOCK = ('qp_solve_time_s', 'compute_time_s')


@cache
def series(task_name: str, kernel: str, solver: str):  # type: ignore[no-untyped-def]
    return run_task(make_task(task_name), RunConfig(kernel=kernel, controller=ControllerConfig(solver=solver)))


def _bvls(problem):  # type: ignore[no-untyped-def]
    """Independent exact solution: the QP as bounded least squares through a Cholesky factor."""
    L = scipy.linalg.cholesky(problem.P, lower=True)
    rhs = -scipy.linalg.solve_triangular(L, problem.q, lower=True)
    result = lsq_linear(L.T, rhs, bounds=(problem.lb, problem.ub), method='bvls', tol=1e-14, max_iter=1000)
    assert result.status >= 1, result.message
    return result.x


@pytest.mark.parametrize('solver', ['daqp', 'active_set'])
@pytest.mark.parametrize('task_name', TASKS)
def test_fused_closed_loop_equals_the_reference_bit_for_bit(task_name: str, solver: str) -> None:
    reference, fused = series(task_name, 'reference', solver), series(task_name, 'fused', solver)
    assert set(fused.columns) == set(reference.columns)
    for name, column in reference.columns.items():
        if name not in WALL_CLOCK:
            assert np.array_equal(fused[name], column), name
    # The QP's own time (measured inside the kernel for active_set) is part of the step's.
    assert fused['qp_solve_time_s'].min() > 0.0
    assert (fused['qp_solve_time_s'] < fused['compute_time_s']).all()


@pytest.mark.parametrize('task_name', TASKS)
def test_active_set_and_daqp_runs_track_alike(task_name: str) -> None:
    """The two exact QP backends give the same movement (the QPs are ill-conditioned: ~1e-7 in activation)."""
    daqp, active = series(task_name, 'fused', 'daqp'), series(task_name, 'fused', 'active_set')
    assert np.abs(daqp['activation'] - active['activation']).max() < 1e-5
    assert np.abs(daqp['incisor_m'] - active['incisor_m']).max() < 1e-8
    assert active['held'].sum() == 0


def test_fused_controller_matches_on_point_targets_and_after_reset() -> None:
    model = build_model()
    sim = Simulator(model, 1e-3)
    reference, fused = TrackingController(model, 1e-3), FusedController(model, 1e-3)
    incisor = model.body_points_m[model.point_index('lower_incisor')]
    points = StepTarget(points=(PointTarget(incisor, incisor + [0.0, -1e-4, -5e-4], np.zeros(3)),))
    for controller in (reference, fused):
        controller.reset()
    a, b = reference.compute(sim.state, points), fused.compute(sim.state, points)
    assert np.array_equal(a.activations, b.activations) and np.array_equal(a.problem.P, b.problem.P)


def test_fused_controller_matches_on_frames_measured_at_a_point() -> None:
    """A frame target measured at a body point, with its rotation weight, gives the reference's QP and
    activations bit for bit, through the kernel (once the kernel silently used the origin's rows)."""
    model = build_model()
    sim = Simulator(model, 1e-3)
    frame = make_task('rest_to_open').target(0.0, 1e-3).frame
    incisor = model.body_points_m[model.point_index('lower_incisor')]
    plain = FusedController(model, 1e-3).compute(sim.state, StepTarget(frame=frame))
    for options in ({'frame_point_m': incisor}, {'rotation_weight_m': 0.02}):
        target = StepTarget(frame=frame, **options)
        a = TrackingController(model, 1e-3).compute(sim.state, target)
        b = FusedController(model, 1e-3).compute(sim.state, target)
        assert np.array_equal(a.activations, b.activations) and np.array_equal(a.problem.P, b.problem.P)
        assert not np.allclose(plain.problem.P, b.problem.P)  # the option changes the problem


def test_fused_path_with_compliant_contact_is_the_reference() -> None:
    """Compliant contact is not in the kernels: both fused classes take the reference's step (before the fix they
    ran rigid contact silently: 2e-3 in activation, 0.17 N in bite force over 0.1 s of the DEV15 clench)."""
    model_config = ModelConfig(contact_compliance_per_kg=1e-3)
    task = make_task('clench_dev15', model_config, duration_s=0.1, force_ramp_s=0.05)
    runs = [run_task(task, RunConfig(kernel=kernel, model=model_config)) for kernel in ('reference', 'fused')]
    for name, column in runs[0].columns.items():
        if name not in WALL_CLOCK:
            assert np.array_equal(runs[1][name], column), name
    rigid = run_task(task, RunConfig(kernel='fused'))
    assert np.abs(rigid['constraint_force_N'] - runs[1]['constraint_force_N']).max() > 1e-3


@pytest.mark.parametrize('task_name', TASKS)
def test_active_set_agrees_with_daqp_and_bvls_on_recorded_problems(task_name: str) -> None:
    """Every 5th recorded problem: active_set is as close to BVLS as daqp is (the conditioning floor).

    cond(P) ~ 1e10 in the paper's units, so activations are determined to ~cond x eps x |a| only:
    daqp and BVLS differ by up to 1.6e-8 (REST->OPEN) and 1.7e-7 (clench) themselves
    (bench/bench_step.py prints all three differences over all 500 problems of each task).
    """
    run = Run(make_task(task_name), RunConfig(kernel='fused', controller=ControllerConfig(solver='active_set')))
    problems = []
    for i in range(run.task.n_steps(run.config.h_s)):
        _, control = run.step()
        assert control.solution.found and control.solution.iterations >= 1
        if i % 5 == 0:
            problems.append(control.problem)
    daqp = make_solver('daqp', 13)
    active = make_solver('active_set', 13)
    err_daqp = err_active = 0.0
    for problem in problems:
        reference = _bvls(problem)
        x_d, x_a = daqp.solve(problem).x, active.solve(problem)
        assert x_a.is_optimal(problem, tol=1e-9)
        err_daqp = max(err_daqp, float(np.abs(x_d - reference).max()))
        err_active = max(err_active, float(np.abs(x_a.x - reference).max()))
    assert err_active <= max(2.0 * err_daqp, 1e-9)
    assert err_active < 1e-6


@pytest.mark.parametrize('cls', [TrackingController, FusedController])
def test_a_chase_time_set_in_place_equals_a_controller_built_with_it(cls: type) -> None:
    """The real-time controller node sets the stream's measured interval in place (no rebuild): same answer."""
    model = build_model()
    sim = Simulator(model, 1e-3)
    target = StepTarget(frame=make_task('rest_to_open').target(0.2, 1e-3).frame)  # mid-movement: a position error
    changed = cls(model, 1e-3)
    before = changed.compute(sim.state, target).activations
    changed.reset()
    changed.set_chase_time(0.015)
    built = cls(model, 1e-3, ControllerConfig(chase_time_s=0.015))
    a, b = changed.compute(sim.state, target), built.compute(sim.state, target)
    assert np.array_equal(a.activations, b.activations) and np.array_equal(a.problem.q, b.problem.q)
    assert not np.allclose(before, a.activations)  # the chase time changes the answer
