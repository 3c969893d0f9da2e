"""Paper-style summary of a run: muscle activations and forces, tracking error, bite force.

Computed from a :class:`~jaw_tasks.core.timeseries.TimeSeries` only, so it applies equally to a
library run and to a series rebuilt from a recorded bag. Per activation: activation (%) and
force (N, the summed tension of its muscle lines, e.g. both mylohyoid parts for RMY) at the start
posture (first step), the peak over the run and the end posture (last step). Mean absolute
incisor position error per axis (mm). For clenches, the achieved bite force: mean over the hold
phase (after the force ramp) and at the end. Late steps (real time: the previous activations
held): how many, their fraction and the longest burst of consecutive ones.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from jaw_sim.model import line_activation_map
from jaw_tasks.core.timeseries import TimeSeries

AXES = ('x (left)', 'y (posterior)', 'z (superior)')


def muscle_forces_N(series: TimeSeries) -> np.ndarray:
    """Force per activation (N, rows x activations): summed tension of its lines."""
    return series['muscle_tension_N'] @ line_activation_map(series.line_names, series.activation_names)


def summarize(series: TimeSeries, *, bite_constraint: str = 'RBITE',
              hold_from_s: float | None = None) -> dict[str, Any]:
    """Summary of one run as plain data (JSON-ready; SI units except where the key says mm or %).

    Parameters
    ----------
    series : TimeSeries
        The run.
    bite_constraint : str
        Constraint whose force is the bite force.
    hold_from_s : float, optional
        Start of the hold phase of a clench, s (the bite statistics use ``t >= hold_from_s``).
    """
    act = series['activation']
    force = muscle_forces_N(series)
    peak = np.argmax(act, axis=0)
    muscles = {}
    for j, name in enumerate(series.activation_names):
        muscles[name] = {
            'start': {'activation_pct': 100 * act[0, j], 'force_N': force[0, j]},
            'peak': {'activation_pct': 100 * act[peak[j], j], 'force_N': float(force[:, j].max()),
                     't_s': float(series['t_s'][peak[j]])},
            'end': {'activation_pct': 100 * act[-1, j], 'force_N': force[-1, j]},
        }
    error = series['incisor_m'] - series['target_incisor_m']
    result: dict[str, Any] = {
        'n_steps': series.n,
        'duration_s': float(series['t_s'][-1] - series['t_s'][0] + (series['t_s'][1] - series['t_s'][0])),
        'muscles': _floats(muscles),
        'incisor_error_mm': {'mean_abs': dict(zip(AXES, (1e3 * np.abs(error).mean(axis=0)).tolist())),
                             'max_abs': dict(zip(AXES, (1e3 * np.abs(error).max(axis=0)).tolist()))},
        'qp': {'non_optimal_steps': sum(s != 'optimal' for s in series.qp_status),
               'held_steps': int(series['held'].sum()),
               'median_compute_time_s': float(np.median(series['compute_time_s']))},
    }
    late = series['late'] > 0
    result['late_steps'] = {'count': int(late.sum()), 'fraction': float(late.mean()),
                            'longest_burst': longest_run(late)}
    if bite_constraint in series.constraint_names and series['target_force_N'].any():
        k = series.constraint_names.index(bite_constraint)
        hold = series['t_s'] >= (hold_from_s or 0.0)
        achieved, target = series['constraint_force_N'][:, k], series['target_force_N'][:, k]
        result['bite_force_N'] = {'target': float(target[-1]), 'hold_mean': float(achieved[hold].mean()),
                                  'end': float(achieved[-1]),
                                  'hold_max_abs_error': float(np.abs(achieved - target)[hold].max())}
    return result


def longest_run(flags: np.ndarray) -> int:
    """Length of the longest run of consecutive true values in ``flags`` (0 if none)."""
    edges = np.diff(np.concatenate(([0], np.asarray(flags, dtype=np.int8), [0])))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return int((ends - starts).max()) if len(starts) else 0


def _floats(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _floats(v) for k, v in value.items()}
    return float(value)


def format_summary(summary: dict[str, Any], title: str = '') -> str:
    """The summary as a plain-text table (activation %, force N; errors in mm)."""
    lines = [title] if title else []
    lines.append(f'{"muscle":8}{"start %":>9}{"N":>8}{"peak %":>9}{"N":>8}{"end %":>9}{"N":>8}')
    for name, m in summary['muscles'].items():
        row = [m[k][f] for k in ('start', 'peak', 'end') for f in ('activation_pct', 'force_N')]
        lines.append(f'{name:8}' + ''.join(f'{v:>9.1f}{w:>8.1f}' for v, w in zip(row[::2], row[1::2])))
    err = summary['incisor_error_mm']['mean_abs']
    lines.append('mean |incisor error| (mm): ' + ', '.join(f'{k} {v:.3f}' for k, v in err.items()))
    if 'bite_force_N' in summary:
        b = summary['bite_force_N']
        lines.append(f'bite force (N): target {b["target"]:.1f}, hold mean {b["hold_mean"]:.2f}, end {b["end"]:.2f}')
    qp = summary['qp']
    lines.append(f'QP: {qp["non_optimal_steps"]} non-optimal, {qp["held_steps"]} held steps; '
                 f'median controller step {1e6 * qp["median_compute_time_s"]:.0f} µs')
    late = summary.get('late_steps')
    if late and late['count']:
        lines.append(f'late steps (previous activations held): {late["count"]} ({100 * late["fraction"]:.1f} %), '
                     f'longest burst {late["longest_burst"]}')
    return '\n'.join(lines)
