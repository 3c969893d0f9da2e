"""The findings of one recorded run, computed from its time series (:mod:`jaw_tasks.analysis.findings`).

Per run, one line each:

* whether it is complete, or stopped: at which time, after how many steps and why (the bag's mark
  or the run folder's ``summary.json``, :func:`jaw_tasks.bag.status.incomplete_reason`, and the
  ERROR diagnostics the nodes recorded, :func:`node_errors`);
* tracking: where the incisor left its target (its distance from the target above
  :data:`TRACKING_TOLERANCE_M`), by how much and when it was largest, and which muscles were
  saturated then; or the largest distance if it never left;
* saturated muscles (activation at least :data:`SATURATED`) and when;
* for a clench, the bite force held against its target;
* the QP: steps not solved optimally, steps whose activations were held, late steps.

:func:`capacity_findings` adds the experiments' capacity per posture beside what the paper
reports (it reports clench targets, no capacities) and explains a capacity run's hold mean
against the search's force tolerance.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from jaw_tasks.analysis.findings import INFO, PROBLEM, WARNING, Finding, FindingGroup, number
from jaw_tasks.bag.reader import BagContents
from jaw_tasks.core.capacity import CapacityCriteria
from jaw_tasks.core.tasks import PAPER_BITE_FORCE_N
from jaw_tasks.core.timeseries import TimeSeries
from jaw_tasks.wire.diagnostics import ERROR, diagnostics_from_cdr
from jaw_tasks.wire.messages import DIAGNOSTICS, SIM_DIAGNOSTICS

#: An activation at least this high is saturated (its upper bound is 1).
SATURATED = 0.999
#: The incisor has left its target where its distance from it exceeds this, m. While no muscle
#: saturates, the incisor lags the paper's quintic movements by at most 0.18 mm (REST→OPEN,
#: OPEN→CLOSE, measured 2026-12-25); where it cannot follow, the distance grows past 0.5 mm.
TRACKING_TOLERANCE_M = 0.25e-3
M_TO_MM = 1e3


@dataclass(frozen=True)
class Interval:
    """Consecutive steps ``[first, last]`` (row indices) and their times, s (``end_s``: end of the last step)."""

    first: int
    last: int
    start_s: float
    end_s: float


def intervals(flags: NDArray[np.bool_], t_s: NDArray[np.float64], h_s: float) -> list[Interval]:
    """The runs of consecutive true ``flags`` as :class:`Interval` s."""
    edges = np.diff(np.concatenate(([0], np.asarray(flags, dtype=np.int8), [0])))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    return [Interval(int(a), int(b), float(t_s[a]), float(t_s[b] + h_s)) for a, b in zip(starts, ends)]


def step_s(series: TimeSeries) -> float:
    """The run's step, s (from its first two rows)."""
    t = series['t_s']
    return float(t[1] - t[0]) if series.n > 1 else 0.0


def saturation(series: TimeSeries, threshold: float = SATURATED) -> dict[str, list[Interval]]:
    """Per activation that reaches ``threshold`` at some step, its saturated intervals."""
    act, t, h = series['activation'], series['t_s'], step_s(series)
    return {name: intervals(act[:, j] >= threshold, t, h) for j, name in enumerate(series.activation_names)
            if (act[:, j] >= threshold).any()}


def tracking_error_m(series: TimeSeries) -> NDArray[np.float64]:
    """Distance of the incisor from its target per step, m."""
    return np.linalg.norm(series['incisor_m'] - series['target_incisor_m'], axis=1)


class NodeError(NamedTuple):
    """An ERROR diagnostic a node recorded: when (s, the stamp of the step it names), which node, what."""

    t_s: float
    node: str
    message: str


def node_errors(contents: BagContents) -> tuple[NodeError, ...]:
    """The ERROR-level diagnostics of the controller and the simulator in a bag, in time order.

    A node that stops the run (the plausibility monitor, a failed solve) says why in one.
    """
    errors = [NodeError(d.t_ns * 1e-9, d.name, d.message)
              for topic in (DIAGNOSTICS, SIM_DIAGNOSTICS) for d in map(diagnostics_from_cdr, (
                  r.data for r in contents.records.get(topic, ()))) if d.level == ERROR]
    return tuple(sorted(errors))


def status_finding(series: TimeSeries, incomplete: str, errors: tuple[NodeError, ...] = ()) -> Finding:
    """Complete (steps, duration) or stopped: when, after how many steps, why.

    A run counts as stopped when something says it is incomplete (``incomplete``) or a node
    recorded an error (``errors``, :func:`node_errors`); it stopped at the first error's time, or
    else after its last step.
    """
    h = step_s(series)
    end_s = float(series['t_s'][-1] + h)
    values = {'steps': float(series.n), 'end_s': end_s}
    if incomplete or errors:
        at_s = errors[0].t_s if errors else end_s
        why = '; '.join([incomplete] * bool(incomplete) + [f'{e.node}: {e.message}' for e in errors[:1]])
        return Finding(f'stopped at {number(at_s, 3)} s after {series.n} steps: {why}', PROBLEM,
                       values | {'stopped_at_s': at_s})
    return Finding(f'complete: {series.n} steps, {number(end_s - float(series["t_s"][0]), 3)} s', INFO, values)


def _small_mm(value_mm: float) -> str:
    return f'{value_mm:.3f} mm' if value_mm >= 0.001 else 'below 0.001 mm'


def tracking_finding(series: TimeSeries, tolerance_m: float = TRACKING_TOLERANCE_M,
                     threshold: float = SATURATED) -> Finding:
    """Where the incisor left its target, by how much, and the muscles saturated while it was away."""
    error = tracking_error_m(series)
    worst = int(np.argmax(error))
    t = series['t_s']
    away = intervals(error > tolerance_m, t, step_s(series))
    values = {'max_error_mm': M_TO_MM * float(error[worst]), 'max_error_t_s': float(t[worst]),
              'tolerance_mm': M_TO_MM * tolerance_m}
    if not away:
        return Finding(f'tracked: incisor within {M_TO_MM * tolerance_m:g} mm of its target throughout '
                       f'(largest {_small_mm(values["max_error_mm"])} at {number(t[worst], 3)} s)', INFO, values)
    first = away[0]
    act = series['activation'][first.first:worst + 1] if worst >= first.first else series['activation'][first.first:]
    saturated = [n for j, n in enumerate(series.activation_names) if (act[:, j] >= threshold).any()]
    values |= {'left_at_s': first.start_s, 'away_s': float(sum(a.end_s - a.start_s for a in away))}
    why = f'; saturated meanwhile: {", ".join(saturated)}' if saturated else '; no muscle saturated meanwhile'
    return Finding(f'left its target at {number(first.start_s, 3)} s (incisor > {M_TO_MM * tolerance_m:g} mm '
                   f'away), up to {number(values["max_error_mm"], 2)} mm at {number(t[worst], 3)} s{why}',
                   WARNING, values)


def saturation_finding(series: TimeSeries, threshold: float = SATURATED) -> Finding:
    """The saturated muscles, each with when it first and last was, and for how long in all."""
    spans = saturation(series, threshold)
    limit = f'≥ {number(100 * threshold, 1)} %'
    if not spans:
        peak = series['activation'].max(axis=0)
        j = int(np.argmax(peak))
        return Finding(f'no muscle saturated ({limit}); highest {series.activation_names[j]} '
                       f'{number(100 * peak[j], 1)} %', INFO, {'highest_pct': 100 * float(peak[j])})
    parts: list[str] = []
    values: dict[str, float] = {}
    for name, spans_of in spans.items():
        total = sum(s.end_s - s.start_s for s in spans_of)
        parts.append(f'{name} {number(spans_of[0].start_s, 3)}–{number(spans_of[-1].end_s, 3)} s'
                     + (f' ({len(spans_of)} spans, {number(total, 3)} s)' if len(spans_of) > 1 else ''))
        values |= {f'{name}.from_s': spans_of[0].start_s, f'{name}.to_s': spans_of[-1].end_s,
                   f'{name}.total_s': float(total)}
    return Finding(f'saturated ({limit}): ' + ', '.join(parts), WARNING, values)


def bite_finding(summary: Mapping[str, Any], hold_from_s: float | None,
                 tolerance: float = CapacityCriteria().force_tolerance) -> Finding | None:
    """The bite force held against its target in the hold (None for a run without one)."""
    bite = summary.get('bite_force_N')
    if not bite or bite['target'] <= 0:
        return None
    relative = (bite['hold_mean'] - bite['target']) / bite['target']
    worst = bite['hold_max_abs_error'] / bite['target']
    values = {'target_N': bite['target'], 'hold_mean_N': bite['hold_mean'], 'relative_mean': relative,
              'relative_max': worst}
    return Finding(f'bite force {number(bite["hold_mean"], 1)} N held (mean from {number(hold_from_s or 0.0, 3)} s) '
                   f'for a {number(bite["target"], 1)} N target ({number(100 * relative, 1)} %, at worst '
                   f'{number(100 * worst, 1)} % off)', WARNING if worst > tolerance else INFO, values)


def qp_finding(series: TimeSeries, summary: Mapping[str, Any]) -> Finding:
    """Steps not solved optimally (first one's time and status), held and late steps."""
    failed = [i for i, s in enumerate(series.qp_status) if s != 'optimal']
    qp, late = summary['qp'], summary['late_steps']
    values = {'non_optimal_steps': float(len(failed)), 'held_steps': float(qp['held_steps']),
              'late_steps': float(late['count'])}
    first = (f' (first at {number(series["t_s"][failed[0]], 3)} s: {series.qp_status[failed[0]]})'
             if failed else '')
    late_text = f', {late["count"]} late steps (longest burst {late["longest_burst"]})' if late['count'] else ''
    level = PROBLEM if failed else WARNING if qp['held_steps'] or late['count'] else INFO
    return Finding(f'QP: {len(failed)} steps not solved optimally{first}, {qp["held_steps"]} held steps{late_text}',
                   level, values)


def run_findings(series: TimeSeries, summary: Mapping[str, Any], *, hold_from_s: float | None = None,
                 incomplete: str = '', errors: tuple[NodeError, ...] = ()) -> tuple[Finding, ...]:
    """The findings of one run: status, tracking, saturation, bite force (clenches), QP."""
    bite = bite_finding(summary, hold_from_s)
    return tuple(f for f in (status_finding(series, incomplete, errors), tracking_finding(series),
                             saturation_finding(series),
                             bite, qp_finding(series, summary)) if f is not None)


def capacity_findings(capacities: Mapping[str, tuple[float, float]], run_summaries: Mapping[str, Mapping[str, Any]],
                      tolerance: float = CapacityCriteria().force_tolerance) -> FindingGroup:
    """The capacity per posture beside the paper, and each capacity run's hold against its search's tolerance.

    Parameters
    ----------
    capacities : mapping
        Clench task name (``clench_dev15``) -> (largest force held, smallest force not held), N.
    run_summaries : mapping
        Run label -> summary; the run ``<task>_capacity`` is the graph run at the capacity.
    tolerance : float
        The search's force tolerance (fraction of the target).
    """
    findings = []
    for task, (held_N, limit_N) in capacities.items():
        posture = task.removeprefix('clench_').upper()
        paper = PAPER_BITE_FORCE_N.get(posture)
        beside = (f'the paper reports no capacity for {posture}, only its clench target {number(paper, 0)} N '
                  f'({number(100 * paper / held_N, 0)} % of this capacity)' if paper is not None and held_N > 0
                  else 'not a posture of the paper')
        findings.append(Finding(f'{posture}: capacity {number(held_N, 1)} N (held; {number(limit_N, 1)} N not); '
                                + beside, INFO, {'capacity_N': held_N, 'limit_N': limit_N}))
        run = run_summaries.get(f'{task}_capacity', {}).get('bite_force_N')
        if run:
            relative = (run['hold_mean'] - held_N) / held_N
            findings.append(Finding(
                f'{posture} capacity run: hold mean {number(run["hold_mean"], 1)} N vs capacity {number(held_N, 1)} N '
                f'({number(100 * relative, 1)} %): the search counts a clench as held within '
                f'{number(100 * tolerance, 0)} % of its target', INFO if abs(relative) <= tolerance else WARNING,
                {'hold_mean_N': run['hold_mean'], 'relative': relative}))
    return FindingGroup('Bite-force capacity per posture', tuple(findings), 'capacity')

