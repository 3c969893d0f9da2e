"""``RunConfig(kernel='compiled')``: the whole closed loop in one compiled call, against the fused and reference paths.

The compiled loop runs the fused path's compiled pieces in the same order on the same inputs, so
whole runs must equal it, and the reference path with the same QP backend, bit for bit (every
column but the wall-clock ones); a failure must stop it where the reference stops, with the same
error and message.
"""
from __future__ import annotations

import dataclasses
from collections.abc import Callable
from functools import cache

import numpy as np
import pytest

from jaw_inverse.errors import SolverError, TargetError
from jaw_inverse.fused import FusedController
from jaw_inverse.qp.active_set import ActiveSetSolver
from jaw_inverse.settings import ControllerConfig
from jaw_inverse.targets import PointTarget, StepTarget
from jaw_sim.errors import ConfigError
from jaw_sim.model import ModelConfig
from jaw_tasks.core.capacity import CapacityCriteria, try_clench
from jaw_tasks.core.compiled_loop import PROGRESS_CHUNK_STEPS, run_compiled
from jaw_tasks.core.errors import InputError
from jaw_tasks.core.loop import Run, RunConfig, run_task
from jaw_tasks.core.tasks import Task, make_task
from jaw_tasks.core.timeseries import TimeSeries

WALL_CLOCK = ('qp_solve_time_s', 'compute_time_s')
TASKS = ('rest_to_open', 'clench_dev15')


def config(kernel: str, **controller: object) -> RunConfig:
    return RunConfig(kernel=kernel, controller=ControllerConfig(solver='active_set', **controller))  # type: ignore[arg-type]


@cache
def series(task_name: str, kernel: str) -> TimeSeries:
    return run_task(make_task(task_name), config(kernel))


def assert_same_rows(mine: TimeSeries, theirs: TimeSeries) -> None:
    assert set(mine.columns) == set(theirs.columns)
    assert mine.qp_status == theirs.qp_status
    for name, column in theirs.columns.items():
        if name not in WALL_CLOCK:
            assert mine[name].shape == column.shape, name
            assert np.array_equal(mine[name], column), name


@pytest.mark.parametrize('task_name', TASKS)
def test_compiled_loop_equals_the_fused_and_reference_paths_bit_for_bit(task_name: str) -> None:
    compiled = series(task_name, 'compiled')
    assert compiled.n == 500
    assert_same_rows(compiled, series(task_name, 'fused'))
    assert_same_rows(compiled, series(task_name, 'reference'))
    # The run tracks (not a run of zeros that equals another run of zeros): the incisor follows its target.
    error = np.linalg.norm(compiled['incisor_m'] - compiled['target_incisor_m'], axis=1)
    assert error.max() < 1e-3 and compiled['activation'].max() > 0.01
    assert compiled['held'].sum() == 0 and set(compiled.qp_status) == {'optimal'}
    # Its own clocks: the QP's time inside the controller's.
    assert (compiled['qp_solve_time_s'] > 0).all()
    assert (compiled['qp_solve_time_s'] < compiled['compute_time_s']).all()


def test_a_controller_model_with_other_constraints_gives_the_fused_rows() -> None:
    """A mismatch study: the controller's model has no posterior wall (1 constraint row, the patient's 2)."""
    task = make_task('rest_to_open', duration_s=0.1)
    mismatch = {'controller_model': ModelConfig(posterior_wall='absent')}
    compiled = run_task(task, dataclasses.replace(config('compiled'), **mismatch))
    assert_same_rows(compiled, run_task(task, dataclasses.replace(config('fused'), **mismatch)))
    assert not np.array_equal(compiled['activation'], run_task(task, config('compiled'))['activation'])


def test_other_controller_settings_give_the_fused_rows() -> None:
    """Normalised preset, damping, L1, a chase time and a muscle fixed at 0 (a bound lb = ub), on a clench."""
    task = make_task('clench_dev10', duration_s=0.1, force_ramp_s=0.05)
    settings = {'preset': 'normalized', 'w_damping': 0.01, 'w_l1': 1e-3, 'chase_time_s': 0.005,
                'bounds': {'RSP': (0.0, 0.0)}}
    compiled = run_task(task, config('compiled', **settings))
    assert_same_rows(compiled, run_task(task, config('fused', **settings)))
    assert np.all(compiled['activation'][:, compiled.activation_names.index('RSP')] == 0.0)
    assert compiled['activation'].max() > 0.01


def test_chunked_calls_with_progress_give_the_same_rows() -> None:
    task = make_task('clench_dev15', duration_s=0.12, force_ramp_s=0.1)
    calls: list[tuple[int, int]] = []
    chunked = run_task(task, config('compiled'), progress=lambda i, n: calls.append((i, n)))
    assert calls == [(PROGRESS_CHUNK_STEPS, 120), (2 * PROGRESS_CHUNK_STEPS, 120), (120, 120)]
    assert_same_rows(chunked, run_task(task, config('compiled')))
    assert_same_rows(chunked, run_task(task, config('fused')))


def raised(run: Callable[[], object]) -> BaseException:
    with pytest.raises(Exception) as info:  # the type is compared by the caller, with the reference path's
        run()
    return info.value


def assert_same_failure(task: Task, kernel_config: Callable[[str], RunConfig], expected: type) -> BaseException:
    """Both paths raise ``expected`` with the same message; returns the compiled path's error."""
    reference = raised(lambda: run_task(task, kernel_config('reference')))
    compiled = raised(lambda: run_task(task, kernel_config('compiled')))
    assert type(reference) is expected and type(compiled) is expected
    assert str(compiled) == str(reference)
    return compiled


def test_an_unreachable_target_stops_both_paths_at_the_same_step() -> None:
    """REST->OPEN moves the incisor 12 mm; with 8 mm allowed both stop where the target passes 8 mm."""
    error = assert_same_failure(make_task('rest_to_open'), lambda k: config(k, max_target_displacement_m=0.008),
                                TargetError)
    assert 'allowed at most 8.0 mm (unreachable)' in str(error)


def test_a_force_target_out_of_range_stops_both_paths_alike() -> None:
    error = assert_same_failure(make_task('clench_dev15'), lambda k: config(k, max_target_force_N=100.0), TargetError)
    assert str(error).startswith('constraint_forces_N[RBITE]: 100.')


@dataclasses.dataclass(frozen=True)
class Altered(Task):
    """A task whose target changes from ``from_s`` on: NaN velocity, a jump to the end pose, or a point target."""

    change: str = 'nan'
    from_s: float = 0.2

    def target(self, t_s: float, h_s: float) -> StepTarget:
        if t_s < self.from_s:
            return super().target(t_s, h_s)
        if self.change == 'jump':
            return super().target(self.duration_s, h_s)
        target = super().target(t_s, h_s)
        assert target.frame is not None
        if self.change == 'nan':
            return StepTarget(target.frame._replace(v_m_s=np.full(3, np.nan)), (), target.constraint_forces_N)
        if self.change == 'point':
            return StepTarget(target.frame, (PointTarget(np.zeros(3), np.zeros(3), np.zeros(3)),))
        return StepTarget(target.frame, frame_point_m=np.zeros(3))


def altered(change: str, task_name: str = 'rest_to_open') -> Altered:
    base = make_task(task_name)
    return Altered(**{f.name: getattr(base, f.name) for f in dataclasses.fields(base)}, change=change)


def test_a_nan_target_stops_both_paths_at_the_same_step() -> None:
    error = assert_same_failure(altered('nan'), config, TargetError)
    assert str(error) == 'frame.v_m_s: must be finite, got [nan, nan, nan]'


def limited(task: Task, kernel: str, max_iter: int, policy: str) -> Callable[[], TimeSeries]:
    """The run of ``task`` with an active_set QP limited to ``max_iter`` iterations."""
    def go() -> TimeSeries:
        run = Run(task, config(kernel, failure_policy=policy))
        solver = ActiveSetSolver(run.model.n_activations, max_iter=max_iter)
        run.controller._solver = solver
        if isinstance(run.controller, FusedController):
            run.controller._kernel_solver = solver
        if kernel == 'compiled':
            return run_compiled(run)
        for _ in range(task.n_steps(run.config.h_s)):
            run.step()
        return run.builder.build()
    return go


def test_a_qp_iteration_limit_mid_run_gives_the_reference_status() -> None:
    """The start needs 17 iterations and the target's jump at 0.2 s 20 (measured): 18 fails at the jump only."""
    task = altered('jump')
    reference = raised(limited(task, 'reference', 18, 'raise'))
    compiled = raised(limited(task, 'compiled', 18, 'raise'))
    assert isinstance(compiled, SolverError) and isinstance(reference, SolverError)
    assert str(compiled) == str(reference) == "t = 0.200000 s: QP solve failed with status 'max_iter' " \
                                              '(active_set, 18 iterations)'
    assert np.array_equal(compiled.solution.x, reference.solution.x)
    assert np.array_equal(compiled.solution.z, reference.solution.z)
    held_reference = limited(task, 'reference', 18, 'hold_previous')()
    held_compiled = limited(task, 'compiled', 18, 'hold_previous')()
    assert_same_rows(held_compiled, held_reference)
    assert held_compiled.qp_status[200] == 'max_iter' and held_compiled['held'][200] == 1.0
    assert held_compiled['held'][:200].sum() == 0


def test_settings_the_kernel_does_not_compute_are_refused_by_name() -> None:
    # The default kernel is 'compiled': another backend or compliant contact names the kernel that has it.
    with pytest.raises(ConfigError, match=r"needs controller.solver 'active_set'; got 'daqp' \(use kernel 'fused'"):
        RunConfig(controller=ControllerConfig(solver='daqp'))
    with pytest.raises(ConfigError, match=r"model.contact_compliance_per_kg is 0.001 .*kernel 'fused' has compliant"):
        RunConfig(model=ModelConfig(contact_compliance_per_kg=1e-3))
    assert RunConfig(kernel='fused', controller=ControllerConfig(solver='daqp')).controller.solver == 'daqp'
    for change, field in (('point', r'StepTarget.points'), ('measured', r'StepTarget.frame_point_m')):
        with pytest.raises(InputError, match=rf'{field}\) \(step 200\) is not computed'):
            run_task(altered(change), config('compiled'))


@pytest.mark.parametrize(('bite_force_N', 'criteria'), [
    (124.0, CapacityCriteria()),  # held: the whole run's rows
    (250.0, CapacityCriteria()),  # the muscles cannot: bite force off at the start of the hold
    (124.0, CapacityCriteria(max_incisor_error_m=1e-11)),  # the incisor leaves a 1e-11 m tolerance at 0.142 s
])
def test_capacity_trials_with_the_compiled_loop_are_the_fused_ones(bite_force_N: float,
                                                                  criteria: CapacityCriteria) -> None:
    """A capacity trial judges the compiled loop's rows as it judges steps: same verdict, reason, force and rows."""
    fused, compiled = (try_clench('clench_dev15', bite_force_N, config(kernel), criteria)
                       for kernel in ('fused', 'compiled'))
    assert (compiled.bite_force_N, compiled.held, compiled.reason) == (fused.bite_force_N, fused.held, fused.reason)
    assert np.array_equal(compiled.achieved_N, fused.achieved_N, equal_nan=True)
    if fused.held:
        assert fused.series is not None and compiled.series is not None
        assert_same_rows(compiled.series, fused.series)
    else:
        assert compiled.series is None and fused.reason.split(' ')[0] in ('bite', 'incisor')



@pytest.mark.parametrize('task_name', TASKS)
def test_the_default_path_agrees_with_the_former_default_fused_daqp(task_name: str) -> None:
    """``RunConfig()`` (compiled loop, active_set) against the former default (fused, daqp), whole runs.

    The QPs are ill-conditioned (cond(P) ~ 1e10): two exact solvers differ per problem by up to
    ~2e-8 (REST->OPEN) and ~2e-7 (clench) in activation, as daqp and BVLS do (bench_step.py); the
    closed loop keeps that size (it does not grow) and the movement is the same to rounding.
    """
    default = RunConfig()
    assert (default.kernel, default.controller.solver) == ('compiled', 'active_set')
    new = run_task(make_task(task_name))
    old = run_task(make_task(task_name), RunConfig(kernel='fused', controller=ControllerConfig(solver='daqp')))
    tolerance = {'rest_to_open': 1e-7, 'clench_dev15': 1e-6}[task_name]
    assert np.abs(new['activation'] - old['activation']).max() < tolerance
    assert np.abs(new['incisor_m'] - old['incisor_m']).max() < 1e-12  # m
    assert np.abs(new['constraint_force_N'] - old['constraint_force_N']).max() < 1e-4  # N, of a 50 N bite
    assert new['held'].sum() == old['held'].sum() == 0
    assert np.abs(new['activation']).max() > 0.05  # muscles work: not two runs of zeros
