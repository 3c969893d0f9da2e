"""Paper-style report of recorded runs: tables, time-series figures and posture views.

:func:`write_report` reads bags (no ROS graph needed), rebuilds each run's time series
(:func:`jaw_tasks.bag_series.series_from_bag`), summarises it with
:func:`jaw_tasks.summary.summarize` and writes into one folder:

* ``report.md`` (figures as relative PNG links) and ``report.html`` (figures embedded as
  base64 PNG), with tables that put the runs side by side, one column group per bag: per
  muscle, activation (%) and force (N) at the start posture, the peak and the end posture; mean
  absolute incisor position error per axis (mm); achieved bite force of the clenches (N); QP health;
* per run, like the paper's Figures 3 and 4: ``<run>_incisor.png`` (target dashed, actual solid
  position and velocity of the incisor point per axis) and ``<run>_muscles.png`` (activations and
  forces of the muscles above 1 % activation at some time), and ``<run>_postures.png`` (start and
  end postures, views like Figure 2);
* once, ``paper_postures.png``: every posture of the paper;
* ``summary.json``: the summaries as numbers.

A bag that cannot be read (truncated, corrupt) is reported in the report and on stderr with a
message naming the file; the other bags are still reported.

Speed: the paper's postures (the slowest figure, ~1.6 s) can be drawn in a forked process while
the bags are read (``fork=True``, what ``jaw-lab report`` does).
"""
from __future__ import annotations

import base64
import html
import json
import re
import sys
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from contextlib import nullcontext
from multiprocessing import get_context
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from numpy.typing import NDArray

from jaw_sim.model import posture_data
from jaw_tasks.bag_series import incisor_body_point_m, series_from_bag
from jaw_tasks.errors import TaskError
from jaw_tasks.figures import plot_posture_views
from jaw_tasks.postures import DATA_POSTURES, posture
from jaw_tasks.summary import AXES, muscle_forces_N, summarize
from jaw_tasks.tasks import BITE_CONSTRAINT
from jaw_tasks.timeseries import TimeSeries

Array = NDArray[np.float64]

M_TO_MM = 1e3
#: A muscle "matters" (is plotted) if its activation exceeds this fraction at some time.
MATTERS_ACTIVATION = 0.01
FIGURE_SIZE_IN = (7.0, 5.5)
MARGINS = {'left': 0.1, 'right': 0.98, 'bottom': 0.09, 'top': 0.94, 'hspace': 0.12}
DPI = 100
AXIS_COLORS = ('tab:blue', 'tab:orange', 'tab:green')
PHASES = ('start', 'peak', 'end')


@dataclass(frozen=True)
class FigureData:
    """A written figure, its size and the arrays it plots (for checks against the run)."""

    path: Path
    size_px: tuple[int, int]
    data: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class RunReport:
    """One bag's part of the report."""

    label: str
    bag: Path
    series: TimeSeries
    hold_from_s: float | None
    summary: dict[str, Any]
    figures: tuple[FigureData, ...]


@dataclass(frozen=True)
class ReportResult:
    """What :func:`write_report` wrote.

    Attributes
    ----------
    markdown, html, summary_json : Path
        The report files.
    runs : tuple of RunReport
        The bags that could be read, in the order given.
    errors : dict of Path to str
        The bags that could not be read and why (the message names the file).
    figures : tuple of FigureData
        Every figure, the paper postures last.
    """

    markdown: Path
    html: Path
    summary_json: Path
    runs: tuple[RunReport, ...]
    errors: dict[Path, str]
    figures: tuple[FigureData, ...]

    @property
    def ok(self) -> bool:
        """True if every bag was read."""
        return not self.errors


# --------------------------------------------------------------------------- data


def hold_from_s(series: TimeSeries, bite_constraint: str = BITE_CONSTRAINT) -> float | None:
    """Start of the hold phase of a clench, s: the first step after the force target is reached.

    Returns a time half a step before that step's start, so ``t_s >= hold_from_s`` selects it
    robustly; None if the run has no bite-force target.
    """
    if bite_constraint not in series.constraint_names:
        return None
    target = series['target_force_N'][:, series.constraint_names.index(bite_constraint)]
    if not target.any():
        return None
    reached = int(np.argmax(target >= target[-1] * (1 - 1e-9)))
    t = series['t_s']
    return float(t[reached] + 0.5 * (t[1] - t[0]))


def incisor_curves_mm(series: TimeSeries) -> dict[str, Array]:
    """Incisor displacement from IP (mm) and velocity (mm/s, central differences), target and actual."""
    ip_m = incisor_body_point_m()
    t = series['t_s']
    curves = {'t_s': t}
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
    ax_p.set_ylabel('incisor from IP (mm)')
    ax_v.set_ylabel('incisor velocity (mm/s)')
    ax_v.set_xlabel('time (s)')
    ax_p.set_title(f'{title}: incisor point (target dashed, actual solid)', fontsize=10)
    ax_p.legend(fontsize=7, ncol=3, loc='best')
    for ax in (ax_p, ax_v):
        ax.grid(True, lw=0.3)
    return _save(fig, canvas, out_png, curves)


def plot_muscles(series: TimeSeries, out_png: Path, title: str) -> FigureData:
    """Activations (%) and forces (N) of the muscles that matter, like Figs 3B/4B."""
    names = muscles_that_matter(series)
    index = [series.activation_names.index(n) for n in names]
    data = {'t_s': series['t_s'], 'names': names,
            'activation_pct': 100 * series['activation'][:, index],
            'force_N': muscle_forces_N(series)[:, index]}
    fig, canvas, (ax_a, ax_f) = _figure(2)
    for j, name in enumerate(names):
        line, = ax_a.plot(data['t_s'], data['activation_pct'][:, j], lw=1.0, label=name)
        ax_f.plot(data['t_s'], data['force_N'][:, j], lw=1.0, color=line.get_color())
    if not names:
        ax_a.text(0.5, 0.5, f'no muscle above {100 * MATTERS_ACTIVATION:.0f} % activation',
                  ha='center', transform=ax_a.transAxes)
    else:
        ax_a.legend(fontsize=7, ncol=min(len(names), 7), loc='best')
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

    REST comes from the data package rather than :func:`jaw_tasks.postures.rest_posture`, whose
    settling takes seconds; tests check that the two agree.
    """
    poses = {name: tuple(posture(name)[1:]) for name in DATA_POSTURES}
    rest = posture_data()['REST']
    solution = rest['rest_solutions'][rest['recommended']]
    return {'REST': (np.array(solution['R'], dtype=float), np.array(solution['p_m'], dtype=float)), **poses}


def plot_paper_postures(out_png: Path) -> FigureData:
    """The paper's postures (Figures 2 and 5), one row each."""
    poses = paper_postures()
    b = incisor_body_point_m()
    path, size = plot_posture_views(poses, out_png, incisor_point_m=b, incisor_at_ip_m=b)
    return FigureData(path, size, {'poses': poses})


# --------------------------------------------------------------------------- tables


@dataclass(frozen=True)
class Table:
    """A table with column groups: ``groups`` (label, span) over ``columns``; ``rows`` of text."""

    title: str
    groups: tuple[tuple[str, int], ...]
    columns: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]

    def markdown(self) -> str:
        """GitHub-flavoured Markdown (a group label prefixes its columns)."""
        header = [self.columns[0]]
        k = 1
        for label, span in self.groups:
            header += [f'{label}: {c}' if c else label for c in self.columns[k:k + span]]
            k += span
        lines = [f'### {self.title}', '', '| ' + ' | '.join(header) + ' |',
                 '|' + '|'.join([':--'] + ['--:'] * (len(header) - 1)) + '|']
        lines += ['| ' + ' | '.join(row) + ' |' for row in self.rows]
        return '\n'.join(lines) + '\n'

    def html(self) -> str:
        """An HTML table with a two-level header."""
        e = html.escape
        groups = ''.join(f'<th colspan="{span}">{e(label)}</th>' for label, span in self.groups)
        columns = ''.join(f'<th>{e(c)}</th>' for c in self.columns[1:])
        body = ''.join('<tr>' + f'<th>{e(row[0])}</th>' + ''.join(f'<td>{e(v)}</td>' for v in row[1:]) + '</tr>'
                       for row in self.rows)
        return (f'<h3>{e(self.title)}</h3><table><thead><tr><th rowspan="2">{e(self.columns[0])}</th>'
                f'{groups}</tr><tr>{columns}</tr></thead><tbody>{body}</tbody></table>')


#: Runs per muscle table (six columns each).
MUSCLE_RUNS_PER_TABLE = 2


def _fmt(value: float | None, digits: int) -> str:
    return '–' if value is None or not np.isfinite(value) else f'{value:.{digits}f}'


def muscle_tables(runs: Sequence[RunReport], per_table: int = MUSCLE_RUNS_PER_TABLE) -> list[Table]:
    """Per muscle: activation (%) and force (N) at start, peak and end; one column group per run.

    At most ``per_table`` runs share a table (six columns each), so tables stay readable; the
    experiment set pairs its runs (two movements, then each posture's two clenches).
    """
    names = list(dict.fromkeys(n for run in runs for n in run.series.activation_names))
    tables = []
    for first in range(0, len(runs), per_table):
        chunk = runs[first:first + per_table]
        rows = []
        for name in names:
            row = [name]
            for run in chunk:
                m = run.summary['muscles'].get(name)
                row += [_fmt(m and m[phase][key], 1) for phase in PHASES for key in ('activation_pct', 'force_N')]
            rows.append(tuple(row))
        columns = ('muscle',) + tuple(f'{phase} {unit}' for _ in chunk for phase in PHASES for unit in ('%', 'N'))
        title = 'Muscle activation (%) and force (N): ' + ', '.join(r.label for r in chunk)
        tables.append(Table(title, tuple((r.label, 6) for r in chunk), columns, tuple(rows)))
    return tables


def error_table(runs: Sequence[RunReport]) -> Table:
    """Mean absolute incisor position error per axis (mm), one column per run."""
    rows = tuple((axis,) + tuple(_fmt(r.summary['incisor_error_mm']['mean_abs'][axis], 3) for r in runs)
                 for axis in AXES)
    return Table('Mean |incisor position error| (mm)', tuple((r.label, 1) for r in runs),
                 ('axis',) + ('mm',) * len(runs), rows)


BITE_ROWS = (('target', 'target (N)'), ('hold_mean', 'achieved, hold mean (N)'), ('end', 'achieved, end (N)'),
             ('hold_max_abs_error', 'max |achieved - target| in hold (N)'))


def bite_table(runs: Sequence[RunReport]) -> Table | None:
    """Achieved bite force of the clenches (N), one column per clench; None without clenches."""
    clenches = [r for r in runs if 'bite_force_N' in r.summary]
    if not clenches:
        return None
    rows = tuple((text,) + tuple(_fmt(r.summary['bite_force_N'][key], 2) for r in clenches)
                 for key, text in BITE_ROWS)
    return Table('Bite force (hold: after the force ramp)', tuple((r.label, 1) for r in clenches),
                 ('',) + ('N',) * len(clenches), rows)


def qp_table(runs: Sequence[RunReport]) -> Table:
    """Steps, non-optimal QP solves, held steps and the median controller step time per run."""
    rows = (('steps',) + tuple(str(r.summary['n_steps']) for r in runs),
            ('non-optimal QP steps',) + tuple(str(r.summary['qp']['non_optimal_steps']) for r in runs),
            ('held steps',) + tuple(str(r.summary['qp']['held_steps']) for r in runs),
            ('median controller step (µs)',) + tuple(
                _fmt(1e6 * r.summary['qp']['median_compute_time_s'], 0) for r in runs))
    return Table('Tracking QP', tuple((r.label, 1) for r in runs), ('',) + ('',) * len(runs), rows)


# --------------------------------------------------------------------------- report


def bag_labels(bags: Sequence[Path]) -> list[str]:
    """Unique, file-name-safe labels: the bag's name, prefixed by its folder's where names repeat.

    ``out/clench_ip/bag`` and ``out/rest_to_open/bag`` (how ``jaw-lab run`` names them) become
    ``clench_ip_bag`` and ``rest_to_open_bag``.
    """
    names = [(bag.stem if bag.suffix == '.mcap' else bag.name) or 'bag' for bag in bags]
    labels: list[str] = []
    for bag, name in zip(bags, names):
        if names.count(name) > 1:
            name = f'{bag.resolve().parent.name}_{name}'
        base = re.sub(r'[^A-Za-z0-9_.-]+', '_', name)
        label, k = base, 2
        while label in labels:
            label, k = f'{base}_{k}', k + 1
        labels.append(label)
    return labels


def report_run(bag: Path, label: str, out_dir: Path) -> RunReport:
    """Read one bag, summarise it and draw its figures.

    Raises
    ------
    TaskError
        The bag cannot be read or does not hold a run (BagError names the file).
    """
    series = series_from_bag(bag)
    hold = hold_from_s(series)
    figures = (plot_incisor(series, out_dir / f'{label}_incisor.png', label),
               plot_muscles(series, out_dir / f'{label}_muscles.png', label),
               plot_start_end_postures(series, out_dir / f'{label}_postures.png'))
    return RunReport(label, bag, series, hold, summarize(series, hold_from_s=hold), figures)


def _stderr(message: str) -> None:
    print(message, file=sys.stderr)


def write_report(bags: Sequence[Path], out_dir: Path, *, labels: Sequence[str] | None = None,
                 tables: Sequence[Table] = (), warn: Callable[[str], None] = _stderr,
                 fork: bool = False) -> ReportResult:
    """Write the report of ``bags`` into ``out_dir`` (created if needed); see the module docstring.

    Parameters
    ----------
    bags : sequence of Path
        Bag folders or ``.mcap`` files; one column group each, in this order.
    out_dir : Path
        Output folder; files of an earlier report there are overwritten.
    labels : sequence of str, optional
        Column-group and figure names, one per bag, unique and file-name-safe (default:
        :func:`bag_labels`).
    tables : sequence of Table
        More tables, put after the standard ones (e.g. the capacity search of the experiments).
    warn : callable
        Receives one line per bag that cannot be read (default: print to stderr).
    fork : bool
        Draw the paper's postures (the slowest figure) in a forked process while the bags are
        read. Forking is safe only in a process that has not started DDS (``jaw-lab report``).

    Raises
    ------
    TaskError
        ``labels`` do not match ``bags`` or are not unique, file-name-safe names.
    """
    out_dir = Path(out_dir)
    bags = [Path(b) for b in bags]
    labels = bag_labels(bags) if labels is None else list(labels)
    if len(labels) != len(bags) or len(set(labels)) != len(labels) or any(
            not re.fullmatch(r'[A-Za-z0-9_.-]+', label) for label in labels):
        raise TaskError(f'report: labels {labels} must be unique file-name-safe names, one per bag')
    out_dir.mkdir(parents=True, exist_ok=True)
    runs: list[RunReport] = []
    errors: dict[Path, str] = {}
    with ProcessPoolExecutor(1, mp_context=get_context('fork')) if fork else nullcontext() as pool:
        paper_png = out_dir / 'paper_postures.png'
        pending = pool.submit(plot_paper_postures, paper_png) if pool is not None else None
        for bag, label in zip(bags, labels):
            try:
                runs.append(report_run(bag, label, out_dir))
            except TaskError as err:
                errors[bag] = str(err)
                warn(f'error: {err}')
        paper = pending.result() if pending is not None else plot_paper_postures(paper_png)
    standard = [t for t in (*muscle_tables(runs), error_table(runs), bite_table(runs), qp_table(runs))
                if t is not None] if runs else []
    tables = standard + list(tables)
    markdown = out_dir / 'report.md'
    markdown.write_text(_markdown(runs, errors, tables, paper), encoding='utf-8')
    page = out_dir / 'report.html'
    page.write_text(_html(runs, errors, tables, paper), encoding='utf-8')
    summary_json = out_dir / 'summary.json'
    summary_json.write_text(json.dumps({r.label: {'bag': str(r.bag), 'hold_from_s': r.hold_from_s, **r.summary}
                                        for r in runs}, indent=1), encoding='utf-8')
    figures = tuple(f for r in runs for f in r.figures) + (paper,)
    return ReportResult(markdown, page, summary_json, tuple(runs), errors, figures)


_TITLE = 'Jaw tracking experiments'
_FIGURE_CAPTIONS = ('incisor point: target (dashed) and actual (solid) position and velocity per axis',
                    'activations and forces of the muscles above 1 % activation',
                    'start and end postures (+: incisor, red circle: incisor at IP, grid 10 mm)')
_PAPER_CAPTION = 'The paper\'s postures (Figures 2 and 5); + incisor, red circle incisor at IP, grid 10 mm'


def _intro(runs: Sequence[RunReport], errors: dict[Path, str]) -> list[tuple[str, str]]:
    """(label, text) lines describing the runs and the unreadable bags."""
    lines = [(r.label, f'{r.bag} — {r.summary["n_steps"]} steps, {r.summary["duration_s"]:.3f} s') for r in runs]
    return lines + [(str(bag), f'ERROR: {message}') for bag, message in errors.items()]


def _markdown(runs: Sequence[RunReport], errors: dict[Path, str], tables: list[Table], paper: FigureData) -> str:
    parts = [f'# {_TITLE}', '']
    parts += [f'- **{label}**: {text}' for label, text in _intro(runs, errors)]
    if errors:
        parts += ['', '## Errors', ''] + [f'- `{bag}`: {message}' for bag, message in errors.items()]
    parts += ['', '## Tables', ''] + [t.markdown() for t in tables]
    parts += ['## Figures', '']
    for run in runs:
        parts += [f'### {run.label}', '']
        parts += [f'![{run.label}: {c}]({f.path.name})\n' for f, c in zip(run.figures, _FIGURE_CAPTIONS)]
    parts += ['### Paper postures', '', f'![{_PAPER_CAPTION}]({paper.path.name})', '']
    return '\n'.join(parts)


def _img(figure: FigureData, caption: str) -> str:
    data = base64.b64encode(figure.path.read_bytes()).decode('ascii')
    return (f'<figure><img alt="{html.escape(caption)}" src="data:image/png;base64,{data}">'
            f'<figcaption>{html.escape(caption)}</figcaption></figure>')


_CSS = ('body{font-family:sans-serif;margin:2em}table{border-collapse:collapse;margin:1em 0}'
        'th,td{border:1px solid #bbb;padding:2px 6px;text-align:right}thead th{background:#eee;text-align:center}'
        'tbody th{text-align:left}.error{color:#b00}img{max-width:100%}')


def _html(runs: Sequence[RunReport], errors: dict[Path, str], tables: list[Table], paper: FigureData) -> str:
    e = html.escape
    parts = [f'<!DOCTYPE html><html><head><meta charset="utf-8"><title>{_TITLE}</title>'
             f'<style>{_CSS}</style></head><body><h1>{_TITLE}</h1><ul>']
    parts += [f'<li><b>{e(label)}</b>: {e(text)}</li>' for label, text in _intro(runs, errors)]
    parts.append('</ul>')
    if errors:
        parts.append('<h2>Errors</h2><ul>' + ''.join(
            f'<li class="error"><code>{e(str(bag))}</code>: {e(message)}</li>' for bag, message in errors.items())
            + '</ul>')
    parts += ['<h2>Tables</h2>'] + [t.html() for t in tables] + ['<h2>Figures</h2>']
    for run in runs:
        parts.append(f'<h3>{e(run.label)}</h3>')
        parts += [_img(f, f'{run.label}: {c}') for f, c in zip(run.figures, _FIGURE_CAPTIONS)]
    parts += ['<h3>Paper postures</h3>', _img(paper, _PAPER_CAPTION), '</body></html>']
    return '\n'.join(parts)
