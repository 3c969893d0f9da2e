"""Matplotlib figures of the report, each written as a PNG.

Per run: the incisor point, the muscles that matter and the start and end postures; once: the
paper's postures. Each is returned as :class:`FigureData`, with the arrays it plots so tests can
check them against the run.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from numpy.typing import NDArray

from jaw_sim.model import posture_data
from jaw_tasks.analysis.muscle_styles import in_legend_order, muscle_style
from jaw_tasks.analysis.posture_views import plot_posture_views
from jaw_tasks.analysis.series import incisor_body_point_m
from jaw_tasks.core.postures import DATA_POSTURES, posture
from jaw_tasks.core.summary import AXES, muscle_forces_N
from jaw_tasks.core.timeseries import TimeSeries

Array = NDArray[np.float64]

M_TO_MM = 1e3
#: A muscle "matters" (is plotted) if its activation exceeds this fraction at some time.
MATTERS_ACTIVATION = 0.01
FIGURE_SIZE_IN = (8.4, 5.5)
#: The right margin leaves room for the legend outside the axes.
MARGINS = {'left': 0.09, 'right': 0.81, 'bottom': 0.09, 'top': 0.94, 'hspace': 0.12}
#: Where a legend goes: right of the axes, top-aligned (outside the data).
LEGEND_OUTSIDE = {'loc': 'upper left', 'bbox_to_anchor': (1.01, 1.0), 'borderaxespad': 0.0, 'fontsize': 7}
DPI = 100
AXIS_COLORS = ('tab:blue', 'tab:orange', 'tab:green')


@dataclass(frozen=True)
class FigureData:
    """A written figure, its size and the arrays it plots (for checks against the run)."""

    path: Path
    size_px: tuple[int, int]
    data: dict[str, Any] = field(default_factory=dict)


# --------------------------------------------------------------------------- curves


def incisor_curves_mm(series: TimeSeries) -> dict[str, Array]:
    """Incisor displacement from IP (mm) and velocity (mm/s, central differences), target and actual; late steps."""
    ip_m = incisor_body_point_m()
    t = series['t_s']
    curves = {'t_s': t, 'late': (series['late'] > 0).astype(float)}
    for key, column in (('target', 'target_incisor_m'), ('actual', 'incisor_m')):
        position_mm = M_TO_MM * (series[column] - ip_m)
        curves[f'{key}_mm'] = position_mm
        curves[f'{key}_mm_s'] = np.gradient(position_mm, t, axis=0)
    return curves


def muscles_that_matter(series: TimeSeries, threshold: float = MATTERS_ACTIVATION) -> tuple[str, ...]:
    """Activation names whose activation exceeds ``threshold`` at some time."""
    peak = series['activation'].max(axis=0)
    return tuple(name for name, a in zip(series.activation_names, peak) if a > threshold)


# --------------------------------------------------------------------------- figures


def _figure(n_rows: int) -> tuple[Figure, FigureCanvasAgg, Any]:
    fig = Figure(figsize=FIGURE_SIZE_IN, dpi=DPI)
    fig.subplots_adjust(**MARGINS)  # fixed margins: an automatic layout costs a draw per figure
    return fig, FigureCanvasAgg(fig), fig.subplots(n_rows, 1, sharex=True)


def _save(fig: Figure, canvas: FigureCanvasAgg, out_png: Path, data: dict[str, Any]) -> FigureData:
    fig.savefig(out_png, dpi=DPI, format='png')
    return FigureData(out_png, canvas.get_width_height(), data)


def plot_incisor(series: TimeSeries, out_png: Path, title: str) -> FigureData:
    """Target (dashed) and actual (solid) incisor position and velocity per axis, like Figs 3A/4A."""
    curves = incisor_curves_mm(series)
    fig, canvas, (ax_p, ax_v) = _figure(2)
    for k, (axis, color) in enumerate(zip(AXES, AXIS_COLORS)):
        for ax, unit in ((ax_p, 'mm'), (ax_v, 'mm_s')):
            ax.plot(curves['t_s'], curves[f'target_{unit}'][:, k], '--', color=color, lw=1.2,
                    label=f'{axis} target')
            ax.plot(curves['t_s'], curves[f'actual_{unit}'][:, k], '-', color=color, lw=1.0,
                    label=f'{axis} actual')
    if curves['late'].any():  # one shaded band per burst of late steps (previous activations held)
        for ax in (ax_p, ax_v):
            ax.fill_between(curves['t_s'], 0, 1, where=curves['late'] > 0, step='post', color='red', alpha=0.2, lw=0,
                            transform=ax.get_xaxis_transform(), label='late steps' if ax is ax_p else None)
    ax_p.set_ylabel('incisor from IP (mm)')
    ax_v.set_ylabel('incisor velocity (mm/s)')
    ax_v.set_xlabel('time (s)')
    ax_p.set_title(f'{title}: incisor point (target dashed, actual solid)', fontsize=10)
    ax_p.legend(**LEGEND_OUTSIDE)
    for ax in (ax_p, ax_v):
        ax.grid(True, lw=0.3)
    return _save(fig, canvas, out_png, curves)


def plot_muscles(series: TimeSeries, out_png: Path, title: str) -> FigureData:
    """Activations (%) and forces (N) of the muscles that matter, like Figs 3B/4B."""
    names = tuple(in_legend_order(muscles_that_matter(series)))
    index = [series.activation_names.index(n) for n in names]
    data: dict[str, Any] = {'t_s': series['t_s'], 'names': names,
                            'activation_pct': 100 * series['activation'][:, index],
                            'force_N': muscle_forces_N(series)[:, index]}
    fig, canvas, (ax_a, ax_f) = _figure(2)
    for j, name in enumerate(names):
        style = muscle_style(name)
        for ax, key in ((ax_a, 'activation_pct'), (ax_f, 'force_N')):
            ax.plot(data['t_s'], data[key][:, j], lw=1.2, color=style.color, ls=style.linestyle,
                    label=f'{name} ({style.group})' if ax is ax_a else None)
    if not names:
        ax_a.text(0.5, 0.5, f'no muscle above {100 * MATTERS_ACTIVATION:.0f} % activation',
                  ha='center', transform=ax_a.transAxes)
    else:
        ax_a.legend(**LEGEND_OUTSIDE)
    ax_a.set_ylabel('activation (%)')
    ax_f.set_ylabel('force (N)')
    ax_f.set_xlabel('time (s)')
    ax_a.set_title(f'{title}: muscles above {100 * MATTERS_ACTIVATION:.0f} % activation', fontsize=10)
    for ax in (ax_a, ax_f):
        ax.grid(True, lw=0.3)
    return _save(fig, canvas, out_png, data)


def plot_start_end_postures(series: TimeSeries, out_png: Path) -> FigureData:
    """Sagittal, frontal and horizontal views of the run's first and last pose (rows 'start', 'end')."""
    poses = {'start': (series.rotation(0), series['p_m'][0]),
             'end': (series.rotation(series.n - 1), series['p_m'][-1])}
    b = incisor_body_point_m()
    path, size = plot_posture_views(poses, out_png, incisor_point_m=b, incisor_at_ip_m=b)
    return FigureData(path, size, {'poses': poses})


def paper_postures() -> dict[str, tuple[Array, Array]]:
    """Every posture of the paper: the data's five and REST (the data's recommended solution).

    REST comes from the data package rather than :func:`jaw_tasks.core.postures.rest_posture`, whose
    settling takes seconds; tests check that the two agree.
    """
    poses = {p.name: (p.R, p.p_m) for p in map(posture, DATA_POSTURES)}
    rest = posture_data()['REST']
    solution = rest['rest_solutions'][rest['recommended']]
    return {'REST': (np.array(solution['R'], dtype=float), np.array(solution['p_m'], dtype=float)), **poses}


def plot_paper_postures(out_png: Path) -> FigureData:
    """The paper's postures (Figures 2 and 5), one row each."""
    poses = paper_postures()
    b = incisor_body_point_m()
    path, size = plot_posture_views(poses, out_png, incisor_point_m=b, incisor_at_ip_m=b)
    return FigureData(path, size, {'poses': poses})
