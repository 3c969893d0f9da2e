"""The summary figure of a run: one page-wide row of three panels, what the findings state, drawn.

1. a movement's incisor displacement from IP per axis (target dashed, actual solid), or a
   clench's bite force (target dashed, achieved solid);
2. the incisor's distance from its target (mm), the tracking tolerance and, shaded, where the
   incisor left its target (:func:`jaw_tasks.analysis.run_findings.tracking_finding`);
3. the activations of the muscles that matter, in their fixed styles
   (:mod:`jaw_tasks.analysis.muscle_styles`), saturated spans marked on the 100 % line.

Legends are outside the axes, to their right.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from jaw_tasks.analysis.muscle_styles import in_legend_order, muscle_style
from jaw_tasks.analysis.report_figures import (
    AXIS_COLORS,
    DPI,
    LEGEND_OUTSIDE,
    FigureData,
    incisor_curves_mm,
    muscles_that_matter,
)
from jaw_tasks.analysis.run_findings import (
    M_TO_MM,
    TRACKING_TOLERANCE_M,
    intervals,
    saturation,
    step_s,
    tracking_error_m,
)
from jaw_tasks.core.summary import AXES
from jaw_tasks.core.tasks import BITE_CONSTRAINT
from jaw_tasks.core.timeseries import TimeSeries

#: 14 in at 100 dpi: the width of a 1400 px page.
SUMMARY_SIZE_IN = (14.0, 3.3)
#: The panels' rectangles (left, bottom, width, height; figure fractions), each leaving room at its
#: right for its legend.
PANELS = ((0.055, 0.15, 0.225, 0.73), (0.395, 0.15, 0.225, 0.73), (0.735, 0.15, 0.19, 0.73))
_LEGEND = {**LEGEND_OUTSIDE, 'handlelength': 2.6}


def _first_panel(ax: Any, series: TimeSeries) -> dict[str, Any]:
    """A clench's bite force, or a movement's incisor displacement; returns what it plotted."""
    t = series['t_s']
    if BITE_CONSTRAINT in series.constraint_names and series['target_force_N'].any():
        k = series.constraint_names.index(BITE_CONSTRAINT)
        target, achieved = series['target_force_N'][:, k], series['constraint_force_N'][:, k]
        ax.plot(t, target, '--', color='k', lw=1.2, label='target')
        ax.plot(t, achieved, '-', color='tab:red', lw=1.0, label='achieved')
        ax.set_ylabel('bite force (N)')
        return {'bite_target_N': target, 'bite_achieved_N': achieved}
    curves = incisor_curves_mm(series)
    for k, (axis, color) in enumerate(zip(AXES, AXIS_COLORS)):
        ax.plot(t, curves['target_mm'][:, k], '--', color=color, lw=1.2, label=f'{axis[0]} target')
        ax.plot(t, curves['actual_mm'][:, k], '-', color=color, lw=1.0, label=f'{axis[0]} actual')
    ax.set_ylabel('incisor from IP (mm)\nx left, y posterior, z superior', fontsize=9)
    return {'target_mm': curves['target_mm'], 'actual_mm': curves['actual_mm']}


def plot_run_summary(series: TimeSeries, out_png: Path, title: str) -> FigureData:
    """Draw the summary figure of ``series`` into ``out_png`` (see the module docstring)."""
    t, h = series['t_s'], step_s(series)
    fig = Figure(figsize=SUMMARY_SIZE_IN, dpi=DPI)
    canvas = FigureCanvasAgg(fig)
    ax_main, ax_error, ax_act = (fig.add_axes(rect) for rect in PANELS)
    data: dict[str, Any] = {'t_s': t, **_first_panel(ax_main, series)}
    ax_main.legend(**_LEGEND)

    error_mm = M_TO_MM * tracking_error_m(series)
    away = intervals(error_mm > M_TO_MM * TRACKING_TOLERANCE_M, t, h)
    ax_error.plot(t, error_mm, color='k', lw=1.0, label='distance')
    ax_error.axhline(M_TO_MM * TRACKING_TOLERANCE_M, color='tab:red', ls=':', lw=1.0,
                     label=f'{M_TO_MM * TRACKING_TOLERANCE_M:g} mm')
    for k, span in enumerate(away):
        ax_error.axvspan(span.start_s, span.end_s, color='tab:red', alpha=0.15, lw=0,
                         label='left target' if k == 0 else None)
    ax_error.set_ylabel('incisor from target (mm)')
    ax_error.legend(**_LEGEND)
    data |= {'error_mm': error_mm, 'left_target_s': tuple((s.start_s, s.end_s) for s in away)}

    names = tuple(in_legend_order(muscles_that_matter(series)))
    act_pct = 100 * series['activation'][:, [series.activation_names.index(n) for n in names]]
    spans = saturation(series)
    for j, name in enumerate(names):
        style = muscle_style(name)
        ax_act.plot(t, act_pct[:, j], color=style.color, ls=style.linestyle, lw=1.3, label=name)
    for k, name in enumerate(spans):  # one bar per saturated muscle, stacked above 100 %
        style = muscle_style(name)
        for span in spans[name]:
            ax_act.plot([span.start_s, span.end_s], [102 + 2 * k] * 2, color=style.color, lw=2, solid_capstyle='butt')
    ax_act.set_ylim(-2, 104 + 2 * len(spans))
    ax_act.set_ylabel('activation (%)')
    if names:
        ax_act.legend(**_LEGEND)
    data |= {'names': names, 'activation_pct': act_pct,
             'saturated_s': {n: tuple((s.start_s, s.end_s) for s in v) for n, v in spans.items()}}

    ax_main.set_title(f'{title}', fontsize=10, loc='left')
    ax_error.set_title('tracking (shaded: incisor left its target)', fontsize=9)
    ax_act.set_title('muscles above 1 % (bars above 100 %: saturated)', fontsize=9)
    for ax in (ax_main, ax_error, ax_act):
        ax.set_xlabel('time (s)')
        ax.grid(True, lw=0.3)
    fig.savefig(out_png, dpi=DPI, format='png')
    return FigureData(out_png, canvas.get_width_height(), data)
