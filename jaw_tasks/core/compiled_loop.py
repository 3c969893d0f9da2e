"""``RunConfig(kernel='compiled')``: a whole task's closed loop in one compiled call.

:func:`run_compiled` samples the task's per-step targets into arrays (in Python, with the task's
own :meth:`~jaw_tasks.core.tasks.Task.target`, so they are the reference's bit for bit), then
:func:`~jaw_tasks.core.loop_kernel.loop_kernel` runs every step (controller, ``active_set`` QP,
simulator) and writes the rows :func:`~jaw_tasks.core.loop.run_task` records into preallocated
columns. The rows equal the fused path's (``kernel='fused'`` with ``solver='active_set'``) bit for
bit, the wall-clock columns aside (``tests/jaw_tasks/core/test_compiled_loop.py``).

A failure stops the loop at its step and raises what the reference path raises there:
:class:`~jaw_inverse.errors.TargetError` (a non-finite, malformed or unreachable target),
:class:`~jaw_inverse.errors.ProblemError` (a non-finite QP), :class:`~jaw_inverse.errors.SolverError`
(a failed QP with ``failure_policy='raise'``; with ``'hold_previous'`` the step is held and recorded
as the reference records it), :class:`~jaw_sim.errors.SimulationError` (the simulator refused the
step). What the kernel does not compute is refused before the first step, naming the setting:
QP backends other than ``active_set`` and compliant contact (:class:`~jaw_tasks.core.loop.RunConfig`),
point targets, frame targets measured at a point or with their own rotation weight, constraint-force
targets whose constraints change from step to step (:func:`sample_targets`).

Measured: see ``bench/bench_step.py`` and docs/performance.md.
"""
from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any, NamedTuple, cast

import numpy as np
from numpy.typing import NDArray

from jaw_inverse.errors import SolverError
from jaw_inverse.fused import FusedController
from jaw_inverse.qp.active_set import STATUS_NAMES, ActiveSetSolver
from jaw_inverse.qp.problem import BoxQP, Solution
from jaw_inverse.targets import StepTarget, check_target
from jaw_sim.errors import SimulationError
from jaw_sim.fused import STEP_BAD_ACTIVATION, STEP_UNSETTLED
from jaw_sim.rotations import quaternion_xyzw
from jaw_tasks.core.errors import InputError, TaskError
from jaw_tasks.core.loop_kernel import LOOP_DONE, LOOP_PROBLEM, LOOP_QP_FAILED, LOOP_TARGET, loop_kernel
from jaw_tasks.core.target_kernel import sample_task_targets
from jaw_tasks.core.tasks import BITE_CONSTRAINT, Task
from jaw_tasks.core.timeseries import TimeSeries
from jaw_tasks.core.trajectories import PoseTrajectory

if TYPE_CHECKING:
    from jaw_tasks.core.loop import Run

Array = NDArray[np.float64]

#: Steps per kernel call when a progress callback is given (it is called after each call).
PROGRESS_CHUNK_STEPS = 50

#: The row columns the kernel writes, in its order (:func:`~jaw_tasks.core.loop_kernel.loop_kernel`).
KERNEL_COLUMNS = ('t_s', 'quaternion', 'p_m', 'twist', 'incisor_m', 'activation', 'muscle_length_m',
                  'muscle_tension_N', 'muscle_active_N', 'constraint_force_N', 'scar_force_N', 'position_error_m',
                  'orientation_error_rad', 'qp_code', 'qp_iterations', 'qp_solve_time_s', 'compute_time_s', 'held',
                  'step_time_s')
#: Kernel columns that are not time-series columns: the QP's status code (the series has its name) and
#: the wall time of each whole step, s (controller, QP, simulator, row; for the benchmark).
PRIVATE_COLUMNS = ('qp_code', 'step_time_s')


class SampledTargets(NamedTuple):
    """A task's per-step targets as arrays, and the target columns of its rows.

    ``times`` are the steps' start times, s (``task.target(times[k], h)`` is step k's target).
    """

    times: Array
    R: Array
    p_m: Array
    v_m_s: Array
    omega_rad_s: Array
    force_rows: NDArray[np.intp]
    force_N: Array
    columns: dict[str, Array]


def _refuse(what: str, step: int) -> InputError:
    return InputError(f"kernel='compiled': {what} (step {step}) is not computed by the compiled loop; "
                      f"use kernel='fused'")


def sample_targets(run: Run, n: int) -> SampledTargets:
    """The task's targets for steps ``0 .. n - 1`` from the simulator's start time, as arrays.

    Times advance as the simulator's do (``t + h`` per step), so every target is the one
    :meth:`Run.step` would ask for. The target columns of the rows (``target_quaternion``,
    ``target_p_m``, ``target_incisor_m``, ``target_force_N``) are computed as :meth:`Run.record` does.
    A :class:`~jaw_tasks.core.tasks.Task` itself (not a subclass) with a
    :class:`~jaw_tasks.core.trajectories.PoseTrajectory` is sampled in one compiled call
    (:func:`~jaw_tasks.core.target_kernel.sample_task_targets`, the same targets bit for bit); any
    other task by calling its ``target`` per step.

    Raises
    ------
    InputError
        A target the kernel does not compute (points, ``frame_point_m``, ``rotation_weight_m``, a
        constraint-force target on other constraints than the first step's), naming it.
    TaskError
        A step without a frame target (the library loop records frame targets).
    TargetError
        A target field of the wrong shape, or a force target on an unknown constraint (the
        reference's message).
    """
    task = run.task
    if type(task) is Task and type(task.trajectory) is PoseTrajectory:
        return _sample_compiled(run, n)
    return _sample_by_calls(run, n)


def _force_columns(run: Run, times: Array, names: tuple[str, ...],
                   force_N: Array) -> tuple[NDArray[np.intp], Array]:
    """The controller's rows of the force targets on ``names``, and the rows' ``target_force_N`` column."""
    controller_names = run.controller.model.constraint_names
    if any(name not in controller_names for name in names):
        _check(run, run.task.target(float(times[0]), run.config.h_s))  # raises: unknown constraint
    model_names = run.model.constraint_names
    target_force = np.zeros((force_N.shape[0], len(model_names)))
    for j, name in enumerate(names):
        if name in model_names:
            target_force[:, model_names.index(name)] = force_N[:, j]
    return np.array([controller_names.index(name) for name in names], dtype=np.intp), target_force


def _sample_compiled(run: Run, n: int) -> SampledTargets:
    """:func:`sample_targets` for a plain :class:`Task` (one compiled call)."""
    task, h = run.task, run.config.h_s
    trajectory = cast(PoseTrajectory, task.trajectory)  # sample_targets checked the type
    times, R, p, v, w = np.empty(n), np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3))
    bite_N, quaternion, target_incisor = np.zeros(n), np.empty((n, 4)), np.empty((n, 3))
    sample_task_targets(run.simulator.state.t_s, h, trajectory.duration_s, trajectory._rotation,  # type: ignore[attr-defined]
                        np.ascontiguousarray(trajectory.start.R, dtype=float), trajectory.start.p_m,
                        trajectory.end.p_m, task.force_ramp_s, task.bite_force_N if task.is_clench else 0.0,
                        np.ascontiguousarray(run._incisor_b, dtype=float), times, R, p, v, w, bite_N, quaternion,
                        target_incisor)
    names = (BITE_CONSTRAINT,) if task.is_clench else ()
    force_N = bite_N[:, None].copy() if task.is_clench else np.zeros((n, 0))
    rows, target_force = _force_columns(run, times, names, force_N)
    columns = {'target_quaternion': quaternion, 'target_p_m': p.copy(), 'target_incisor_m': target_incisor,
               'target_force_N': target_force}
    return SampledTargets(times, R, p, v, w, rows, force_N, columns)


def _sample_by_calls(run: Run, n: int) -> SampledTargets:
    """:func:`sample_targets` by calling the task's ``target`` per step."""
    h, task = run.config.h_s, run.task
    times, R, p, v, w = np.empty(n), np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3))
    quaternion, target_incisor = np.empty((n, 4)), np.empty((n, 3))
    forces: list[list[float]] = []
    first: tuple[str, ...] | None = None
    t = run.simulator.state.t_s
    for i in range(n):
        times[i] = t
        target = task.target(t, h)
        t = t + h
        if target.points:
            raise _refuse('a point target (StepTarget.points)', i)
        if target.frame_point_m is not None:
            raise _refuse('a frame target measured at a point (StepTarget.frame_point_m)', i)
        if target.rotation_weight_m is not None:
            raise _refuse('a frame target with its own rotation weight (StepTarget.rotation_weight_m)', i)
        frame = target.frame
        if frame is None:
            raise TaskError(f'{task.name}: the library loop records frame targets; this task gave none')
        keys = tuple(target.constraint_forces_N)
        if first is None:
            first = keys
        elif keys != first:
            raise _refuse(f'constraint-force targets on {list(keys)} after {list(first)} '
                          '(StepTarget.constraint_forces_N)', i)
        try:
            R[i], p[i], v[i], w[i] = frame
        except (TypeError, ValueError):
            _check(run, target)  # raises the reference's TargetError naming the field
            raise
        forces.append([float(f) for f in target.constraint_forces_N.values()])
        quaternion[i] = quaternion_xyzw(frame.R)
        target_incisor[i] = frame.R @ run._incisor_b + frame.p_m
    names = first or ()
    force_N = np.array(forces, dtype=float).reshape(n, len(names))
    rows, target_force = _force_columns(run, times, names, force_N)
    columns = {'target_quaternion': quaternion, 'target_p_m': p.copy(), 'target_incisor_m': target_incisor,
               'target_force_N': target_force}
    return SampledTargets(times, R, p, v, w, rows, force_N, columns)


def _check(run: Run, target: StepTarget) -> None:
    """The reference's target check (raises TargetError naming the field)."""
    cfg = run.controller.config
    check_target(target, run.controller.model.constraint_names, max_displacement_m=cfg.max_target_displacement_m,
                 max_force_N=cfg.max_target_force_N, reference_point_m=run.controller._incisor_b)


def new_rows(n: int, n_activations: int, n_lines: int, n_constraints: int) -> dict[str, Array]:
    """Empty columns for ``n`` rows, in :data:`KERNEL_COLUMNS` order."""
    shapes = {'quaternion': (4,), 'p_m': (3,), 'twist': (6,), 'incisor_m': (3,), 'activation': (n_activations,),
              'muscle_length_m': (n_lines,), 'muscle_tension_N': (n_lines,), 'muscle_active_N': (n_lines,),
              'constraint_force_N': (n_constraints,), 'scar_force_N': (3,)}
    return {name: np.zeros((n, *shapes.get(name, ()))) for name in KERNEL_COLUMNS}


class CompiledLoop:
    """The kernel's arguments for one :class:`~jaw_tasks.core.loop.Run` and the loop's memory between calls.

    Parameters
    ----------
    run : Run
        A run set up with ``kernel='compiled'`` (fused simulator and controller, ``active_set``); it
        is read, not stepped.
    n : int
        Number of steps (rows).
    """

    def __init__(self, run: Run, n: int) -> None:
        sim, ctl = run.simulator, run.controller
        solver = ctl._solver
        if not isinstance(solver, ActiveSetSolver):
            raise InputError(f"kernel='compiled': controller.solver must be 'active_set'; got {solver.name!r}")
        if not isinstance(ctl, FusedController):
            raise InputError(f"kernel='compiled' runs a Run set up with kernel='compiled'; got {run.config.kernel!r}")
        self.run, self.n, self.solver = run, n, solver
        cfg = ctl.config
        state = sim.state
        nc = len(sim.constraint_names)
        model, na = run.model, run.model.n_activations
        self.state = (state.R.copy(), state.com_m.copy(), state.v_m_s.copy(), state.omega_rad_s.copy(),
                      np.array([state.t_s]), sim._active.copy())
        self.sim = (run.config.h_s, model.mass_kg, sim.evaluator._static, sim.unilateral, model.com_body_m,
                    model.point_index('body_origin'), model.point_index('lower_incisor'))
        self.ctl = (ctl.model.mass_kg, ctl._predictor.evaluator._static, ctl._active, ctl.model.com_body_m,
                    ctl._chase_s, ctl._frame_scale, ctl._impulse_scale, cfg.w_motion, cfg.w_force, ctl._normalize,
                    ctl._l2, ctl._l1, cfg.w_damping, ctl.lower, ctl.upper, solver.active_tol, solver.max_iter,
                    solver.dual_tol, solver._work, np.zeros(2, dtype=np.int64), cfg.failure_policy == 'hold_previous',
                    cfg.max_target_displacement_m, cfg.max_target_force_N,
                    np.ascontiguousarray(ctl._incisor_b, dtype=float))
        nq = ctl.model.n_activations
        if nq != na:
            sim._check_activations(np.zeros(nq))  # raises as the reference's first step: the shape the patient needs
        self.qp = (np.zeros(nq), np.zeros(nq), np.zeros(2, dtype=np.int64), np.zeros(nq, dtype=np.int64),
                   np.zeros(nq), np.zeros(nq * nq + nq), np.zeros(nq))
        self.targets = sample_targets(run, n)
        self.rows = new_rows(n, na, len(model.line_names), nc)
        self._kernel_targets = (self.targets.R, self.targets.p_m, self.targets.v_m_s, self.targets.omega_rad_s,
                                self.targets.force_rows, self.targets.force_N)
        self._kernel_rows = tuple(self.rows[name] for name in KERNEL_COLUMNS)
        self.done = 0

    def advance(self, stop: int) -> None:
        """Run the steps up to ``stop`` (exclusive).

        Raises
        ------
        TargetError, ProblemError, SolverError, SimulationError
            As the reference path raises them at the failing step (see the module docstring).
        """
        try:
            status, step, detail = loop_kernel(self.done, stop, self.state, self.sim, self.ctl, self.qp,
                                               self._kernel_targets, self._kernel_rows)
        except np.linalg.LinAlgError as err:
            raise SimulationError(f't = {self.state[4][0]:.6f} s: KKT system is singular ({err})') from err
        self.done = step
        if status != LOOP_DONE:
            self._raise(status, step, detail)

    def _raise(self, status: int, step: int, detail: int) -> None:
        """Raise the reference's error for the loop's stop at ``step``."""
        t_s = float(self.state[4][0])
        ctl = self.run.controller
        if status == LOOP_TARGET:
            _check(self.run, self.run.task.target(float(self.targets.times[step]), self.run.config.h_s))
            raise AssertionError(f'step {step}: the compiled target check refused a target the reference accepts')
        n = ctl.model.n_activations
        problem_data = self.qp[5]
        problem = BoxQP(problem_data[:n * n].reshape(n, n), problem_data[n * n:], ctl.lower, ctl.upper)
        if status == LOOP_PROBLEM:
            problem.check()  # raises ProblemError naming the defect
            raise AssertionError(f'step {step}: the compiled QP check refused a problem the reference accepts')
        if status == LOOP_QP_FAILED:
            iterations = int(self.rows['qp_iterations'][step])
            solution = Solution(self.qp[4].copy(), STATUS_NAMES[detail], False, iterations,
                                float(self.rows['qp_solve_time_s'][step]), self.qp[6].copy(), self.solver.name,
                                {'backend_status': detail})
            raise SolverError(f't = {t_s:.6f} s: QP solve failed with status {solution.status!r} '
                              f'({solution.solver}, {iterations} iterations)', solution)
        if detail == STEP_BAD_ACTIVATION:
            self.run.simulator._check_activations(self.qp[0])  # raises naming the muscle
        what = 'unilateral constraint set did not settle' if detail == STEP_UNSETTLED else \
            'non-finite velocity after the step'
        raise SimulationError(f't = {t_s:.6f} s: {what}')

    def series(self) -> TimeSeries:
        """The rows of the steps run so far as a :class:`TimeSeries` (the columns :meth:`Run.record` writes).

        The columns are views of the loop's arrays; the rows of steps already run are never written again.
        """
        m, k = self.run.model, self.done
        series = TimeSeries(m.activation_names, m.line_names, m.constraint_names)
        columns: dict[str, Any] = {name: self.rows[name][:k] for name in KERNEL_COLUMNS
                                   if name not in PRIVATE_COLUMNS}
        columns.update({name: value[:k] for name, value in self.targets.columns.items()})
        columns['late'] = np.zeros(k)  # the library loop applies every answer at its own step
        series.columns = columns
        series.qp_status = [STATUS_NAMES[int(c)] for c in self.rows['qp_code'][:k]]
        return series


def run_compiled(run: Run, progress: Callable[[int, int], None] | None = None) -> TimeSeries:
    """Run ``run``'s task to its end in compiled steps and return its time series.

    Parameters
    ----------
    run : Run
        The task set up with ``RunConfig(kernel='compiled')``.
    progress : callable, optional
        Called as ``progress(step, n_steps)`` after every :data:`PROGRESS_CHUNK_STEPS` steps and at the end.
    """
    n = run.task.n_steps(run.config.h_s)
    loop = CompiledLoop(run, n)
    chunk = n if progress is None else PROGRESS_CHUNK_STEPS
    while loop.done < n:
        loop.advance(min(loop.done + chunk, n))
        if progress is not None:
            progress(loop.done, n)
    return loop.series()
