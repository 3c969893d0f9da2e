"""Bite-force capacity of a posture: the largest target force a clench holds stably.

A clench at target ``F`` is *held* (:func:`held_clench`) if, in the library loop
(:func:`jaw_tasks.core.loop.run_task`):

* the achieved bite force stays within :attr:`CapacityCriteria.force_tolerance` (2 %) of the target
  during the hold (the steps after the force ramp),
* the incisor stays within :attr:`CapacityCriteria.max_incisor_error_m` (0.5 mm) of its target
  throughout, and
* every QP solve is optimal (none failed or held).

:func:`find_capacity` assumes that a posture which holds ``F`` also holds any smaller force, brackets
the capacity by doubling or halving from the task's default (the paper's) target, then bisects
the bracket.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from jaw_inverse.errors import InverseError
from jaw_sim.errors import JawSimError
from jaw_tasks.core.errors import TaskError
from jaw_tasks.core.loop import RunConfig, run_task
from jaw_tasks.core.tasks import BITE_CONSTRAINT, MAX_BITE_FORCE_N, make_task
from jaw_tasks.core.timeseries import TimeSeries

#: Smallest force the search tries, N.
MIN_FORCE_N = 1.0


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
    """One clench of the search: its target, whether it was held, and why not."""

    bite_force_N: float
    held: bool
    reason: str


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


def try_clench(task_name: str, bite_force_N: float, config: RunConfig | None = None,
               criteria: CapacityCriteria = CapacityCriteria(), **task_options: float) -> Trial:
    """Run clench ``task_name`` at ``bite_force_N`` in the library and judge it (:func:`held_clench`).

    ``task_options`` (``duration_s``, ``force_ramp_s``) go to :func:`jaw_tasks.core.tasks.make_task`.
    """
    config = config or RunConfig()
    task = make_task(task_name, config.model, bite_force_N=bite_force_N, **task_options)
    try:
        series = run_task(task, config)
    except (JawSimError, InverseError) as err:
        return Trial(bite_force_N, False, f'run failed: {err}')
    held, reason = held_clench(series, bite_force_N, task.force_ramp_s - 0.5 * config.h_s, criteria)
    return Trial(bite_force_N, held, reason)


def find_capacity(task_name: str, config: RunConfig | None = None,
                  criteria: CapacityCriteria = CapacityCriteria(),
                  progress: Callable[[Trial], None] | None = None, **task_options: float) -> Capacity:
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
    **task_options : float
        Options of every trial's task (``duration_s``, ``force_ramp_s``; default: the task's).

    Raises
    ------
    TaskError
        ``task_name`` is not a clench.
    """
    config = config or RunConfig()
    start = make_task(task_name, config.model, **task_options)
    if not start.is_clench:
        raise TaskError(f'capacity: {task_name!r} is not a clench')
    trials: list[Trial] = []

    def attempt(force_N: float) -> bool:
        trial = try_clench(task_name, force_N, config, criteria, **task_options)
        trials.append(trial)
        if progress is not None:
            progress(trial)
        return trial.held

    lo, hi, force = 0.0, math.inf, start.bite_force_N  # the task's default: the paper's target
    while lo == 0.0 or hi == math.inf:  # bracket by doubling up or halving down
        if attempt(force):
            lo = force
            if force >= MAX_BITE_FORCE_N:
                break
            force = min(2 * force, MAX_BITE_FORCE_N)
        else:
            hi = force
            if force <= MIN_FORCE_N:
                break
            force = max(force / 2, MIN_FORCE_N)
    while lo > 0.0 and hi < math.inf and hi - lo > criteria.resolution_N:
        middle = 0.5 * (lo + hi)
        if attempt(middle):
            lo = middle
        else:
            hi = middle
    return Capacity(task_name, lo, hi, tuple(trials))
