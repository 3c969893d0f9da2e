"""Bite-force capacity of a posture: the largest target force a clench holds stably.

A clench at target ``F`` is *held* (:func:`held_clench`) if, in the library loop
(:func:`jaw_tasks.core.loop.run_task`):

* the achieved bite force stays within :attr:`CapacityCriteria.force_tolerance` (2 %) of the target
  during the hold (the steps after the force ramp),
* the incisor stays within :attr:`CapacityCriteria.max_incisor_error_m` (0.5 mm) of its target
  throughout, and
* every QP solve is optimal (none failed or held).

:func:`find_capacity` assumes that a posture which holds ``F`` also holds any smaller force. It starts
at the task's default (the paper's) target, brackets the capacity (up: times
:data:`BRACKET_UP_FACTOR`; down: halving), then narrows the bracket to ``resolution_N``. A trial that
fails because the muscles cannot produce the force stops at the first hold step (the end of the
ramp) with the force ``A`` they did produce; the capacity is then close to ``A / (1 - tolerance)``
(the largest target that ``A`` is within tolerance of), so the next trial goes just below that
estimate and the one after just above what held: about 4 trials instead of 9-13 of a bisection, to
the same resolution (bench/bench_study.py measures both). Without an estimate (a failure of
another kind) the bracket is bisected.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from jaw_inverse.errors import InverseError
from jaw_sim.errors import JawSimError
from jaw_tasks.core.compiled_loop import PROGRESS_CHUNK_STEPS, CompiledLoop
from jaw_tasks.core.errors import TaskError
from jaw_tasks.core.loop import Run, RunConfig
from jaw_tasks.core.postures import Posture
from jaw_tasks.core.tasks import BITE_CONSTRAINT, MAX_BITE_FORCE_N, Task, clench, make_task
from jaw_tasks.core.timeseries import TimeSeries

#: Smallest force the search tries, N.
MIN_FORCE_N = 1.0
#: Bracketing up multiplies the held force by this: x4 reaches above every capacity of the paper's postures
#: from their targets in one or two trials, and stays below the forces (~600 N at DEV15) where the incisor,
#: not the force, breaks first during the ramp (a failure that gives no estimate).
BRACKET_UP_FACTOR = 4.0


@dataclass(frozen=True)
class CapacityCriteria:
    """When a clench counts as held; see the module docstring.

    Parameters
    ----------
    force_tolerance : float
        Largest ``|achieved - target| / target`` during the hold.
    max_incisor_error_m : float
        Largest distance of the incisor from its target over the run, m.
    resolution_N : float
        The search stops when the bracket is this narrow, N.
    """

    force_tolerance: float = 0.02
    max_incisor_error_m: float = 0.5e-3
    resolution_N: float = 1.0


class Trial(NamedTuple):
    """One clench of the search: its target, whether it was held, and why not.

    ``achieved_N`` is the bite force produced at the step where a trial broke the force criterion
    in the hold (NaN otherwise). ``series`` is the whole run of a held trial (None otherwise): the
    same rows as :func:`~jaw_tasks.core.loop.run_task` of that clench, so a caller needs no rerun.
    """

    bite_force_N: float
    held: bool
    reason: str
    achieved_N: float = math.nan
    series: TimeSeries | None = None


class Capacity(NamedTuple):
    """Outcome of :func:`find_capacity`.

    ``capacity_N`` is the largest force held (0 if not even :data:`MIN_FORCE_N` is), ``limit_N``
    the smallest force found not held (``inf`` if :data:`MAX_BITE_FORCE_N` is held).
    """

    task_name: str
    capacity_N: float
    limit_N: float
    trials: tuple[Trial, ...]


def held_clench(series: TimeSeries, bite_force_N: float, hold_from_s: float,
                criteria: CapacityCriteria = CapacityCriteria()) -> tuple[bool, str]:
    """Whether a clench run held its target; the reason if not (``''`` if held).

    Parameters
    ----------
    series : TimeSeries
        The run (with the ``RBITE`` constraint).
    bite_force_N : float
        Its target force, N.
    hold_from_s : float
        Start of the hold phase, s.
    criteria : CapacityCriteria
        The thresholds.
    """
    hold = series['t_s'] >= hold_from_s
    achieved = series['constraint_force_N'][hold, series.constraint_names.index(BITE_CONSTRAINT)]
    force_error = float(np.abs(achieved - bite_force_N).max() / bite_force_N)
    incisor_error = float(np.linalg.norm(series['incisor_m'] - series['target_incisor_m'], axis=1).max())
    bad_qp = sum(s != 'optimal' for s in series.qp_status) + int(series['held'].sum())
    if force_error > criteria.force_tolerance:
        return False, f'bite force off by {100 * force_error:.1f} % in the hold'
    if incisor_error > criteria.max_incisor_error_m:
        return False, f'incisor error {1e3 * incisor_error:.2f} mm'
    if bad_qp:
        return False, f'{bad_qp} non-optimal or held QP steps'
    return True, ''


def _clench_task(task_name: str, config: RunConfig, at: Posture | None, **options: float) -> Task:
    return make_task(task_name, config.model, **options) if at is None else clench(at, config.model, **options)


def try_clench(task_name: str, bite_force_N: float, config: RunConfig | None = None,
               criteria: CapacityCriteria = CapacityCriteria(), *, at: Posture | None = None,
               **task_options: float) -> Trial:
    """Run clench ``task_name`` (or a clench at posture ``at``) at ``bite_force_N`` in the library and judge it.

    The run stops at the first step that breaks a criterion of :func:`held_clench` (force off in the
    hold, incisor too far, a non-optimal or held QP step): the verdict is the same as judging the whole
    run, at a fraction of its cost for the trials that fail (half of a search's). Only the reason may
    name a different criterion than :func:`held_clench` would when several are broken.
    ``task_options`` (``duration_s``, ``force_ramp_s``) go to the task.
    """
    config = config or RunConfig()
    task = _clench_task(task_name, config, at, bite_force_N=bite_force_N, **task_options)
    try:
        return _run_until_broken(task, config, criteria)
    except (JawSimError, InverseError) as err:
        return Trial(bite_force_N, False, f'run failed: {err}')


def _run_until_broken(task: Task, config: RunConfig, criteria: CapacityCriteria) -> Trial:
    """Step ``task`` and judge every step as :func:`held_clench` judges the rows; stop at the first failure."""
    run = Run(task, config)
    if config.kernel == 'compiled':
        return _run_compiled_until_broken(run, criteria)
    k = run.model.constraint_names.index(BITE_CONSTRAINT)
    incisor_b = run.model.body_points_m[run.model.point_index('lower_incisor')]
    hold_from_s = task.force_ramp_s - 0.5 * config.h_s
    for _ in range(task.n_steps(config.h_s)):
        frame = run.target().frame  # the target the step uses (a function of the simulator's time)
        if frame is None:
            raise TaskError(f'{task.name}: a clench needs a frame target; none at t = {run.simulator.state.t_s:.3f} s')
        record, control = run.step()
        if record.t_s >= hold_from_s:
            force_error = abs(float(record.constraint_force_N[k]) - task.bite_force_N) / task.bite_force_N
            if force_error > criteria.force_tolerance:
                return Trial(task.bite_force_N, False, f'bite force off by {100 * force_error:.1f} % in the hold '
                             f'(at {record.t_s:.3f} s)', float(record.constraint_force_N[k]))
        incisor_error = float(np.linalg.norm(record.incisor_m - (frame.R @ incisor_b + frame.p_m)))
        if incisor_error > criteria.max_incisor_error_m:
            return Trial(task.bite_force_N, False,
                         f'incisor error {1e3 * incisor_error:.2f} mm (at {record.t_s:.3f} s)')
        if control.solution.status != 'optimal' or control.held:
            return Trial(task.bite_force_N, False, f'non-optimal or held QP step at {record.t_s:.3f} s')
    return Trial(task.bite_force_N, True, '', series=run.builder.build())


def _first_broken(series: TimeSeries, rows: range, task: Task, k: int, hold_from_s: float,
                  criteria: CapacityCriteria) -> Trial | None:
    """The trial of the first of ``rows`` that breaks a criterion, as :func:`_run_until_broken` judges a step."""
    t_s, force, held = series['t_s'], series['constraint_force_N'][:, k], series['held']
    incisor, target = series['incisor_m'], series['target_incisor_m']
    for i in rows:
        if t_s[i] >= hold_from_s:
            force_error = abs(float(force[i]) - task.bite_force_N) / task.bite_force_N
            if force_error > criteria.force_tolerance:
                return Trial(task.bite_force_N, False, f'bite force off by {100 * force_error:.1f} % in the hold '
                             f'(at {t_s[i]:.3f} s)', float(force[i]))
        incisor_error = float(np.linalg.norm(incisor[i] - target[i]))
        if incisor_error > criteria.max_incisor_error_m:
            return Trial(task.bite_force_N, False, f'incisor error {1e3 * incisor_error:.2f} mm (at {t_s[i]:.3f} s)')
        if series.qp_status[i] != 'optimal' or held[i]:
            return Trial(task.bite_force_N, False, f'non-optimal or held QP step at {t_s[i]:.3f} s')
    return None


def _run_compiled_until_broken(run: Run, criteria: CapacityCriteria) -> Trial:
    """:func:`_run_until_broken` with the compiled loop (``kernel='compiled'``), judged every 50 steps.

    The same verdicts, reasons and rows: the compiled loop's rows are the fused path's bit for bit,
    and each row is judged with the step-by-step expressions. A failure of the loop at step ``i``
    (raised) counts only if none of the rows before it broke a criterion, as when stepping.
    """
    task = run.task
    k = run.model.constraint_names.index(BITE_CONSTRAINT)
    hold_from_s = task.force_ramp_s - 0.5 * run.config.h_s
    n = task.n_steps(run.config.h_s)
    loop = CompiledLoop(run, n)
    while loop.done < n:
        start = loop.done
        try:
            loop.advance(min(start + PROGRESS_CHUNK_STEPS, n))
        except (JawSimError, InverseError):
            broken = _first_broken(loop.series(), range(start, loop.done), task, k, hold_from_s, criteria)
            if broken is not None:
                return broken
            raise
        broken = _first_broken(loop.series(), range(start, loop.done), task, k, hold_from_s, criteria)
        if broken is not None:
            return broken
    return Trial(task.bite_force_N, True, '', series=loop.series())


def find_capacity(task_name: str, config: RunConfig | None = None,
                  criteria: CapacityCriteria = CapacityCriteria(),
                  progress: Callable[[Trial], None] | None = None, *, at: Posture | None = None,
                  **task_options: float) -> Capacity:
    """Largest bite force clench ``task_name`` holds, to ``criteria.resolution_N``.

    Parameters
    ----------
    task_name : str
        A clench of :data:`jaw_tasks.core.tasks.TASKS`, e.g. ``'clench_dev15'``.
    config : RunConfig, optional
        Step, models and controller settings.
    criteria : CapacityCriteria
        When a clench counts as held, and the resolution of the search.
    progress : callable, optional
        Called with each :class:`Trial` as it finishes.
    at : Posture, optional
        Clench at this posture instead of the task's (e.g. a bite-force map's grid posture); the
        search starts from ``task_name``'s default force.
    **task_options : float
        Options of every trial's task (``duration_s``, ``force_ramp_s``; default: the task's).

    Raises
    ------
    TaskError
        ``task_name`` is not a clench.
    """
    config = config or RunConfig()
    start = make_task(task_name, config.model, **task_options)
    if at is not None:
        start = (_clench_task(task_name, config, at, bite_force_N=start.bite_force_N, **task_options)
                 if start.is_clench else start)
    if not start.is_clench:
        raise TaskError(f'capacity: {task_name!r} is not a clench')
    trials: list[Trial] = []

    def attempt(force_N: float) -> Trial:
        trial = try_clench(task_name, force_N, config, criteria, at=at, **task_options)
        trials.append(trial)
        if progress is not None:
            progress(trial)
        return trial

    resolution = criteria.resolution_N
    lo, hi, force = 0.0, math.inf, start.bite_force_N  # the task's default: the paper's target
    estimate = math.nan
    while True:
        trial = attempt(force)
        if trial.held:
            lo = force
            if force > estimate:  # the estimate was low: bisect from here on
                estimate = math.nan
        else:
            hi = force
            # the force the muscles produced when it fell short: capacity ~ produced / (1 - tolerance)
            produced = trial.achieved_N
            estimate = produced / (1.0 - criteria.force_tolerance) if 0.0 < produced < force else math.nan
        if (trial.held and force >= MAX_BITE_FORCE_N) or (not trial.held and force <= MIN_FORCE_N):
            break
        if lo > 0.0 and hi < math.inf and hi - lo <= resolution:
            break
        force = _next_force(lo, hi, estimate, trial.held, resolution)
    return Capacity(task_name, lo, hi, tuple(trials))


def _next_force(lo: float, hi: float, estimate: float, last_held: bool, resolution: float) -> float:
    """The next trial force of :func:`find_capacity` given the bracket ``[lo, hi]`` and the estimate."""
    if hi == math.inf:
        return min(BRACKET_UP_FACTOR * lo, MAX_BITE_FORCE_N)
    if lo == 0.0 and not math.isfinite(estimate):
        return max(hi / 2, MIN_FORCE_N)
    if math.isfinite(estimate):
        # just above what held, or just below the estimate
        guess = lo + resolution if last_held else estimate - 0.5 * resolution
        if lo < guess < hi:
            return guess
    return 0.5 * (lo + hi)
