"""The tracking controller and the paper's tasks: optimality, accuracy, clench, replay, regularisers."""
from __future__ import annotations

from functools import cache

import numpy as np
import pytest
import scipy.linalg
from scipy.optimize import lsq_linear

from jaw_inverse.controller import TrackingController
from jaw_inverse.errors import ControllerConfigError, SolverError
from jaw_inverse.qp.osqp_backend import OsqpSolver
from jaw_inverse.qp.registry import make_solver
from jaw_inverse.settings import ControllerConfig
from jaw_inverse.targets import PointTarget, StepTarget
from jaw_sim.model import ModelConfig, build_model, posture_data
from jaw_sim.rotations import (
    log_so3,
)
from jaw_sim.simulator import Simulator
from jaw_tasks.core.loop import Run, RunConfig, run_task
from jaw_tasks.core.postures import posture
from jaw_tasks.core.tasks import make_task


@cache
def library_run(task_name: str, **controller: float) -> tuple:
    """Run a task once per configuration; returns (task, series, QPs of every 25th step, activations)."""
    task = make_task(task_name)
    run = Run(task, RunConfig(controller=ControllerConfig(**controller)))
    problems = []
    for i in range(task.n_steps(run.config.h_s)):
        _, control = run.step()
        if i % 25 == 0:
            problems.append((control.problem, control.solution.x))
    return task, run.builder.build(), problems


def bvls(problem):
    """Independent exact solution: the QP as bounded least squares through a Cholesky factor."""
    L = scipy.linalg.cholesky(problem.P, lower=True)
    rhs = -scipy.linalg.solve_triangular(L, problem.q, lower=True)
    result = lsq_linear(L.T, rhs, bounds=(problem.lb, problem.ub), method='bvls', tol=1e-14, max_iter=1000)
    assert result.status >= 1, result.message
    return result.x


def failing_controller(policy: str) -> tuple[TrackingController, object]:
    model = build_model()
    controller = TrackingController(model, 1e-3, ControllerConfig(failure_policy=policy))
    controller._solver = OsqpSolver(model.n_activations, max_iter=1)  # cannot converge in one iteration
    return controller, make_task('rest_to_open')


@pytest.mark.parametrize('task_name', ['rest_to_open', 'clench_dev15'])
def test_activations_agree_with_an_independent_exact_solver(task_name):
    _, _, problems = library_run(task_name)
    worst = max(np.abs(x - bvls(problem)).max() for problem, x in problems)
    assert worst < 1e-5


@pytest.mark.parametrize('solver', ['daqp', 'osqp_refined'])
def test_exact_backends_agree_on_recorded_controller_problems(solver):
    """The recorded QPs are ill-conditioned (cond ~1e10); both exact backends still agree with BVLS."""
    _, _, problems = library_run('rest_to_open')
    backend = make_solver(solver, 13)
    worst = max(np.abs(backend.solve(problem).x - bvls(problem)).max() for problem, _ in problems)
    assert worst < 1e-5
    assert np.median([np.linalg.cond(problem.P) for problem, _ in problems]) > 1e8


@pytest.mark.parametrize('task_name', ['rest_to_open', 'open_to_close'])
def test_hinge_movements_track_within_half_a_millimetre(task_name):
    _, series, _ = library_run(task_name)
    error = np.abs(series['incisor_m'] - series['target_incisor_m']).mean(axis=0)
    assert np.all(error < 0.5e-3), error
    assert set(series.qp_status) == {'optimal'}
    # The movement really happened: the incisor travelled more than 10 mm.
    assert np.linalg.norm(series['incisor_m'][-1] - series['incisor_m'][0]) > 10e-3


def test_rest_to_open_ends_at_the_open_posture():
    _, series, _ = library_run('rest_to_open')
    open_incisor = np.array(posture_data()['OPEN']['lower_incisor_m'])
    assert np.linalg.norm(series['incisor_m'][-1] - open_incisor) < 0.5e-3


def test_clench_at_dev15_reaches_50_N_and_holds_the_posture():
    task = make_task('clench_dev15', bite_force_N=50.0)
    series = run_task(task)
    k = series.constraint_names.index('RBITE')
    hold = series['t_s'] >= task.force_ramp_s
    bite = series['constraint_force_N'][hold, k]
    assert np.all(np.abs(bite - 50.0) <= 0.02 * 50.0)
    drift = np.linalg.norm(series['incisor_m'] - series['target_incisor_m'], axis=1).max()
    assert drift < 0.5e-3
    # The closers do the work: the bite is not produced by passive forces.
    assert series['activation'][-1].max() > 0.05


def test_open_loop_replay_reproduces_the_tracked_motion():
    task, series, _ = library_run('rest_to_open')
    model = build_model(task.model_config(ModelConfig()))
    sim = Simulator(model, 1e-3, task.start.state(model))
    deviation = max(np.linalg.norm(sim.step(a).incisor_m - x)
                    for a, x in zip(series['activation'], series['incisor_m']))
    assert deviation < 1e-6


def test_l1_selects_fewer_muscles_than_l2():
    _, l2, _ = library_run('rest_to_open')
    _, l1, _ = library_run('rest_to_open', w_l1=0.05, w_l2=0.01)
    count = lambda s: (s['activation'] > 1e-3).sum(axis=1).mean()  # noqa: E731
    assert count(l1) < count(l2) - 0.5


def test_damping_lowers_the_peak_activation_rate():
    _, plain, _ = library_run('rest_to_open')
    _, damped, _ = library_run('rest_to_open', w_damping=100.0)
    rate = lambda s: np.abs(np.diff(s['activation'], axis=0)).max() / 1e-3  # noqa: E731
    assert rate(damped) < 0.5 * rate(plain)
    assert np.all(np.abs(damped['incisor_m'] - damped['target_incisor_m']).mean(axis=0) < 0.5e-3)


def test_per_muscle_bounds_model_a_missing_muscle():
    series = run_task(make_task('rest_to_open', duration_s=0.1),
                      RunConfig(controller=ControllerConfig(bounds={'RSP': (0.0, 0.0), 'RDI': (0.0, 0.2)})))
    names = series.activation_names
    assert series['activation'][:, names.index('RSP')].max() == 0.0
    assert series['activation'][:, names.index('RDI')].max() <= 0.2 + 1e-12
    with pytest.raises(ControllerConfigError, match=r"bounds: unknown muscle 'LSM'; the model has \['RAT'"):
        TrackingController(build_model(), 1e-3, ControllerConfig(bounds={'LSM': (0.0, 1.0)}))
    with pytest.raises(ControllerConfigError, match=r'bounds\[RSM\]\[1\]: 1.5 is out of range; allowed \[0.2, 1.0\]'):
        ControllerConfig(bounds={'RSM': (0.2, 1.5)})


def test_point_targets_track_a_single_point():
    """A single incisor-point target (partly unconstrained motion) tracks the hinge opening."""
    model = build_model()
    task = make_task('rest_to_open', duration_s=0.2)
    sim = Simulator(model, 1e-3, task.start.state(model))
    controller = TrackingController(model, 1e-3)
    incisor = model.body_points_m[model.point_index('lower_incisor')]
    for i in range(200):
        t = i * 1e-3
        (R0, p0), (R1, p1) = task.trajectory.pose_at(t), task.trajectory.pose_at(t + 1e-3)
        x0, x1 = R0 @ incisor + p0, R1 @ incisor + p1
        result = controller.compute(sim.state, StepTarget(points=(PointTarget(incisor, x0, (x1 - x0) / 1e-3),)))
        record = sim.step(result.activations)
        assert np.linalg.norm(record.incisor_m - x0) < 0.5e-3
    assert result.position_error_m < 0.5e-3


def test_a_failed_qp_raises_by_default():
    controller, task = failing_controller('raise')
    state = task.start.state(controller.model)
    with pytest.raises(SolverError, match=r"t = 0.000000 s: QP solve failed with status 'max_iter'"):
        controller.compute(state, task.target(0.0, 1e-3))


def test_a_failed_qp_holds_the_previous_activations_when_asked_and_says_so():
    controller, task = failing_controller('hold_previous')
    controller.reset(np.full(controller.model.n_activations, 0.25))
    result = controller.compute(task.start.state(controller.model), task.target(0.0, 1e-3))
    assert result.held and result.solution.status == 'max_iter'
    np.testing.assert_array_equal(result.activations, 0.25)


def test_controller_with_a_mismatched_model_still_tracks():
    """Patient with the 200 g fragment, controller assuming 126 g: tracking degrades gracefully."""
    config = RunConfig(model=ModelConfig(fragment_mass='repo_as_coded_200g'))
    series = run_task(make_task('rest_to_open'), config)
    error = np.abs(series['incisor_m'] - series['target_incisor_m']).mean(axis=0)
    assert np.all(error < 1.0e-3)


def test_normalized_preset_tracks_with_unit_free_weights():
    series = run_task(make_task('rest_to_open'),
                      RunConfig(controller=ControllerConfig(preset='normalized', w_l2=1e-5)))
    error = np.abs(series['incisor_m'] - series['target_incisor_m']).mean(axis=0)
    assert np.all(error < 0.5e-3), error


def test_several_weighted_points_fit_the_whole_pose():
    """Three non-collinear points (incisor, condyle, molar) pin the pose: it follows the 6-DOF path."""
    model = build_model()
    task = make_task('rest_to_open', duration_s=0.2)
    sim = Simulator(model, 1e-3, task.start.state(model))
    controller = TrackingController(model, 1e-3)
    names = ('lower_incisor', 'right_condyle', 'right_molar')
    body = [model.body_points_m[model.point_index(n)] for n in names]
    for i in range(200):
        (R0, p0), (R1, p1) = task.trajectory.pose_at(i * 1e-3), task.trajectory.pose_at((i + 1) * 1e-3)
        points = tuple(PointTarget(b, R0 @ b + p0, (R1 @ b + p1 - R0 @ b - p0) / 1e-3, w)
                       for b, w in zip(body, (1.0, 0.5, 2.0)))
        record = sim.step(controller.compute(sim.state, StepTarget(points=points)).activations)
        assert np.linalg.norm(log_so3(R0 @ record.R.T)) < np.radians(0.5)


def test_warm_up_leaves_no_trace():
    model = build_model(ModelConfig(bite_planes=('RBITE',)))
    controller = TrackingController(model, 1e-3)
    controller.reset(np.full(model.n_activations, 0.3))
    controller.warm_up()
    np.testing.assert_array_equal(controller.previous_activations, 0.3)
    sim = Simulator(model, 1e-3, posture('DEV15').state(model))
    before = sim.state
    sim.warm_up()
    assert sim.state is before
