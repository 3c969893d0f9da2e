"""Missed goals: a run that finished but did not do what it was asked is a warning, with the numbers.

From a run's summary (:func:`jaw_tasks.core.summary.summarize`), :func:`missed_goals` lists

* a bite-force target not held within :attr:`GoalBounds.force_tolerance` during the hold (the
  capacity search's criterion, :class:`jaw_tasks.core.capacity.CapacityCriteria`), with the
  achieved force and, if known, the posture's capacity;
* an incisor error above :attr:`GoalBounds.max_incisor_error_m` on some axis at some step (the
  paper's movements stay below 0.71 mm here, its clenches below 1e-5 mm).

The QP may solve every step optimally and still miss: a target beyond what the muscles can hold
is met as closely as they can, so the QP status alone does not say whether the goal was reached.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class GoalBounds:
    """When a run counts as having missed its goal.

    Parameters
    ----------
    force_tolerance : float
        Largest ``|achieved - target| / target`` of the bite force during the hold.
    max_incisor_error_m : float
        Largest incisor position error on any axis at any step, m.
    """

    force_tolerance: float = 0.02
    max_incisor_error_m: float = 1e-3


def missed_goals(summary: dict[str, Any], *, bounds: GoalBounds = GoalBounds(),
                 capacity_N: float | None = None) -> list[str]:
    """One warning line per missed goal of the run summarised in ``summary`` (empty if none).

    Parameters
    ----------
    summary : dict
        A run's summary (:func:`jaw_tasks.core.summary.summarize`).
    bounds : GoalBounds
        The thresholds.
    capacity_N : float, optional
        The posture's bite-force capacity, N (the largest force it holds), if known.
    """
    warnings = []
    bite = summary.get('bite_force_N')
    if bite and bite['target'] > 0:
        relative = bite['hold_max_abs_error'] / bite['target']
        if relative > bounds.force_tolerance:
            capacity = (f'the posture holds at most {capacity_N:.1f} N (capacity search)' if capacity_N is not None
                        else 'the posture\'s capacity is unknown here (`jaw-lab experiments` measures it)')
            warnings.append(f'bite force target {bite["target"]:.1f} N not reached in the hold: achieved mean '
                            f'{bite["hold_mean"]:.1f} N, off by up to {bite["hold_max_abs_error"]:.1f} N '
                            f'({100 * relative:.0f} %; tolerance {100 * bounds.force_tolerance:g} %); {capacity}')
    worst_axis, worst_mm = max(summary['incisor_error_mm']['max_abs'].items(), key=lambda kv: kv[1])
    if worst_mm > 1e3 * bounds.max_incisor_error_m:
        warnings.append(f'incisor error up to {worst_mm:.2f} mm on {worst_axis} (bound '
                        f'{1e3 * bounds.max_incisor_error_m:g} mm)')
    return warnings
