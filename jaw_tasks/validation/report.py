"""``jaw-lab validate`` report: every reference run reproduced, overlays and agreement tables (Markdown + HTML).

:func:`run_all` reproduces the seven reference folders (``rightchew`` has inputs only: its
outputs were never recorded, so it is listed, not compared) and the measurements that explain
the gaps (:data:`EXPLANATIONS`); :func:`write_validation_report` writes ``report.md`` (figures
as PNG links), ``report.html`` (figures embedded) and ``agreement.json`` into an empty folder.
Tables reuse :class:`jaw_tasks.analysis.report_tables.Table`.
"""
from __future__ import annotations

import base64
import html
import json
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from jaw_tasks.analysis.findings import (
    FINDINGS_CSS,
    INFO,
    WARNING,
    Finding,
    FindingGroup,
    findings_html,
    findings_json,
    findings_markdown,
)
from jaw_tasks.analysis.report_tables import Table
from jaw_tasks.validation.compare import (
    Trace,
    agreement,
    distance_rms,
    mean_correlation,
)
from jaw_tasks.validation.explanations import EXPLANATIONS, Explanation, measure
from jaw_tasks.validation.report_artisynth import ArtiSynthMeasurements, artisynth_tables, findings, measure_artisynth
from jaw_tasks.validation.runs_forward import FORCE_RANGE_N, hingeopenchew, leftchew
from jaw_tasks.validation.runs_inverse import inverse, peak_pattern
from jaw_tasks.validation.runs_passive import (
    RunResult,
    incisor_force,
    stability,
    stiffness,
)
from jaw_tasks.validation.tables import flat_table, fmt

#: The runs, in report order.
RUNS: dict[str, Callable[..., RunResult]] = {
    'incisorForce': incisor_force, 'stiffness': stiffness, 'stability': stability, 'inverse': inverse,
    'hingeopenchew': hingeopenchew, 'leftchew': leftchew}
#: Title of the findings of ArtiSynth's reruns with forces.
RERUN_FINDINGS = "ArtiSynth's reruns (hemi inverse, passive with forces, recorded drive)"
#: Thresholds the issue sets for a gap that needs an explanation.
RMS_THRESHOLD_MM = 1.0
CORRELATION_THRESHOLD = 0.9
#: At most this many muscles per force overlay (largest reference range first).
MAX_MUSCLES_PLOTTED = 6


@dataclass(frozen=True)
class ValidationResult:
    """What :func:`write_validation_report` wrote and measured."""

    markdown: Path
    html: Path
    runs: tuple[RunResult, ...]
    explanations: tuple[tuple[Explanation, float, float], ...]
    seconds: float


def summary_row(run: RunResult) -> tuple[float, float, float]:
    """(incisor distance RMS mm, mean incisor-axis correlation, mean force/excitation correlation) of a run."""
    incisor = run.traces[0]
    others = [t for t in run.traces if not t.vector]
    force_r = mean_correlation(others[0], FORCE_RANGE_N if others[0].unit == 'N' else 0.01) if others else float('nan')
    return distance_rms(incisor), mean_correlation(incisor, 1.0), force_r


def _overlay(trace: Trace, out_png: Path) -> Path:
    columns = list(range(len(trace.columns)))
    if not trace.vector:
        ranges = trace.theirs.max(axis=0) - trace.theirs.min(axis=0)
        columns = [int(j) for j in np.argsort(-ranges)[:MAX_MUSCLES_PLOTTED]]
    fig = Figure(figsize=(7.0, 1.6 + 1.3 * len(columns)), dpi=90)
    FigureCanvasAgg(fig)
    axes = np.atleast_1d(fig.subplots(len(columns), 1, sharex=True))
    for ax, j in zip(axes, columns):
        ax.plot(trace.t_s, trace.theirs[:, j], 'k--', lw=1.2, label='ArtiSynth')
        ax.plot(trace.t_s, trace.ours[:, j], 'tab:blue', lw=1.0, label='jaw_lab')
        ax.set_ylabel(f'{trace.columns[j]} ({trace.unit})')
    axes[0].set_title(trace.name, fontsize=10)
    axes[0].legend(loc='best', fontsize=8)
    axes[-1].set_xlabel('t (s)')
    fig.tight_layout()
    fig.savefig(out_png)
    return out_png


def _fmt_small(x: float) -> str:
    """Two decimals, or three significant digits below 0.01 (a fitted excitation of 0.001)."""
    return f'{x:.3g}' if np.isfinite(x) and 0 < abs(x) < 0.01 else fmt(x)


def agreement_tables(runs: tuple[RunResult, ...]) -> list[Table]:
    """Per trace and column: RMS and max difference, correlation, best lag, reference range."""
    tables = []
    for run in runs:
        rows = []
        for trace in run.traces:
            for a in agreement(trace):
                if not trace.vector and a.reference_range <= (FORCE_RANGE_N if trace.unit == 'N' else 0.01):
                    continue
                rows.append((f'{trace.name.split(": ", 1)[1]} {a.column}', fmt(a.rms, 3 if trace.unit == '1' else 2),
                             fmt(a.max_abs, 3 if trace.unit == '1' else 2), fmt(a.correlation, 3),
                             fmt(1e3 * a.lag_s, 0), fmt(a.reference_range, 3 if trace.unit == '1' else 2),
                             trace.unit))
        tables.append(flat_table(f'{run.name} ({run.setup})', ('quantity', 'RMS difference', 'max difference',
                                                                    'correlation', 'best lag ms', 'ArtiSynth range',
                                                                    'unit'), rows))
    return tables


def within_thresholds(rms_mm: float, force_correlation: float) -> bool:
    """Whether a run agrees: incisor RMS within the threshold, force correlation (if any) at least its threshold."""
    weak = np.isfinite(force_correlation) and force_correlation < CORRELATION_THRESHOLD
    return rms_mm <= RMS_THRESHOLD_MM and not weak


def summary_table(runs: tuple[RunResult, ...], notes: dict[str, str]) -> Table:
    """One row per run: incisor RMS, correlations, whether it is within the thresholds, explanation."""
    rows = []
    for run in runs:
        rms, r_inc, r_force = summary_row(run)
        ok = within_thresholds(rms, r_force)
        rows.append((run.name, fmt(rms), fmt(r_inc, 3), fmt(r_force, 3), 'yes' if ok else 'no',
                     notes.get(run.name, '')))
    rows.append(('rightchew', '–', '–', '–', '–', 'inputs only: its .raw outputs are empty (never recorded)'))
    return flat_table('Agreement with ArtiSynth (intact jaw)',
                       ('run', 'incisor RMS distance mm', 'incisor correlation', 'force/excitation correlation',
                        'within 1 mm / 0.9', 'explanation'), rows)


def validation_findings(runs: tuple[RunResult, ...], notes: dict[str, str]) -> list[FindingGroup]:
    """One line per run: incisor RMS distance and correlations against ArtiSynth, within the thresholds or why not."""
    lines = []
    for run in runs:
        rms, r_inc, r_force = summary_row(run)
        ok = within_thresholds(rms, r_force)
        verdict = (f'within {RMS_THRESHOLD_MM:g} mm / {CORRELATION_THRESHOLD:g}' if ok else
                   f'outside {RMS_THRESHOLD_MM:g} mm / {CORRELATION_THRESHOLD:g}: {notes.get(run.name, "unexplained")}')
        lines.append(Finding(f'{run.name}: incisor RMS distance {fmt(rms)} mm, correlation {fmt(r_inc, 3)}, '
                             f'force/excitation correlation {fmt(r_force, 3)}; {verdict}', INFO if ok else WARNING,
                             {'rms_mm': rms, 'incisor_correlation': r_inc, 'force_correlation': r_force}))
    return [FindingGroup('Agreement with ArtiSynth (intact jaw)', tuple(lines))]


def explanation_table(measured: tuple[tuple[Explanation, float, float], ...]) -> Table:
    """Each measured explanation: run, change, metric before and after."""
    rows = tuple((e.run, e.metric, e.a_label, _fmt_small(a), e.b_label, _fmt_small(b)) for e, a, b in measured)
    return flat_table('Measured explanations of the gaps', ('run', 'metric', 'case A', 'A', 'case B', 'B'), rows)


Measured = tuple[tuple[Explanation, float, float], ...]


def run_all(progress: Callable[[str], None] = print, explain: bool = True,
            runs_to_do: Mapping[str, Callable[[], RunResult]] | None = None) -> tuple[tuple[RunResult, ...], Measured]:
    """Reproduce the runs (default :data:`RUNS`, full length) and, with ``explain``, the explanation experiments."""
    todo = RUNS if runs_to_do is None else runs_to_do
    runs = []
    for i, (name, fn) in enumerate(todo.items()):
        start = time.perf_counter()
        runs.append(fn())
        progress(f'[{i + 1}/{len(todo)}] {name}: incisor RMS {summary_row(runs[-1])[0]:.2f} mm '
                 f'({time.perf_counter() - start:.0f} s)')
    measured = []
    if explain:
        by_name = {r.name: r for r in runs}
        items = [e for e in EXPLANATIONS if e.run in by_name]
        for k, item in enumerate(items):
            start = time.perf_counter()
            before, after = measure(item, by_name[item.run])
            measured.append((item, before, after))
            progress(f'[explain {k + 1}/{len(items)}] {item.run}: {item.metric}: {item.a_label} {_fmt_small(before)}, '
                     f'{item.b_label} {_fmt_small(after)} ({time.perf_counter() - start:.0f} s)')
    return tuple(runs), tuple(measured)


def _img(path: Path, caption: str) -> str:
    data = base64.b64encode(path.read_bytes()).decode('ascii')
    return (f'<figure><img alt="{html.escape(caption)}" src="data:image/png;base64,{data}">'
            f'<figcaption>{html.escape(caption)}</figcaption></figure>')


_CSS = ('body{font-family:sans-serif;margin:2em}table{border-collapse:collapse;margin:1em 0}'
        'th,td{border:1px solid #bbb;padding:2px 6px;text-align:right}thead th{background:#eee;text-align:center}'
        'tbody th{text-align:left}img{max-width:100%}' + FINDINGS_CSS)
_TITLE = 'jaw_lab vs ArtiSynth: its reruns with forces and the recorded reference runs'


def write_validation_report(out_dir: Path, progress: Callable[[str], None] = print, explain: bool = True,
                            runs_to_do: Mapping[str, Callable[[], RunResult]] | None = None,
                            artisynth: Callable[[Callable[[str], None]], ArtiSynthMeasurements] | None
                            = measure_artisynth) -> ValidationResult:
    """Run everything and write ``report.md``, ``report.html`` and ``agreement.json`` into ``out_dir``.

    ``runs_to_do`` replaces :data:`RUNS` (e.g. short windows); it must include ``inverse``.
    ``artisynth`` measures the comparisons with ArtiSynth's own reruns
    (:func:`~jaw_tasks.validation.report_artisynth.measure_artisynth`; None leaves them out); the
    report then opens with their findings.

    Raises
    ------
    FileExistsError
        ``out_dir`` exists and is not empty (nothing is overwritten).
    """
    out_dir = Path(out_dir)
    if out_dir.exists() and any(out_dir.iterdir()):
        raise FileExistsError(f'{out_dir}: output folder is not empty; choose a new or empty one')
    start = time.perf_counter()
    runs, measured = run_all(progress, explain, runs_to_do)
    reruns = artisynth(progress) if artisynth is not None else None
    out_dir.mkdir(parents=True, exist_ok=True)
    notes = {item.run: item.summary for item, _, _ in measured if item.summary}
    tables = [summary_table(runs, notes)] + ([explanation_table(measured)] if measured else []) \
        + agreement_tables(runs)
    figures: list[tuple[RunResult, list[Path]]] = []
    for run in runs:
        paths = [_overlay(t, out_dir / f'{run.name}_{k}.png') for k, t in enumerate(run.traces)]
        figures.append((run, paths))
    inv = next(r for r in runs if r.name == 'inverse')
    pattern = peak_pattern(inv)
    peak = flat_table('inverse: excitations at peak opening (t = 0.502 s, right side)',
                       ('muscle', 'jaw_lab', 'ArtiSynth'),
                       [(m, fmt(a, 3), fmt(b, 3)) for m, (a, b) in pattern.items()])
    tables.insert(2 if measured else 1, peak)
    groups = validation_findings(runs, notes)
    if reruns is not None:  # the reruns' summary tables first, their per-quantity tables after the recorded runs'
        groups.insert(0, FindingGroup(RERUN_FINDINGS,
                                      tuple(Finding(line) for line in findings(reruns))))
        tables = artisynth_tables(reruns) + tables + agreement_tables(reruns.runs())
    md = [f'# {_TITLE}', '', findings_markdown(groups), 'Set-ups, sources and thresholds: `docs/validation.md`.', '']
    md += [t.markdown() for t in tables]
    for run, paths in figures:
        md += [f'## {run.name}', '', f'Set-up: {run.setup}.', ''] + [f'* {n}' for n in run.notes] + ['']
        md += [f'![{run.name} {k}]({p.name})' for k, p in enumerate(paths)] + ['']
    html_parts = [(f'<!DOCTYPE html><html><head><meta charset="utf-8"><title>{_TITLE}</title><style>{_CSS}</style>'
                  f'</head><body><h1>{_TITLE}</h1>'), findings_html(groups)] + [t.html() for t in tables]
    for run, paths in figures:
        html_parts += [f'<h2>{html.escape(run.name)}</h2><p>Set-up: {html.escape(run.setup)}.</p><ul>']
        html_parts += [f'<li>{html.escape(n)}</li>' for n in run.notes] + ['</ul>']
        html_parts += [_img(p, t.name) for p, t in zip(paths, run.traces)]
    html_parts.append('</body></html>')
    (out_dir / 'report.md').write_text('\n'.join(md), encoding='utf-8')
    (out_dir / 'report.html').write_text('\n'.join(html_parts), encoding='utf-8')
    compared = runs + (reruns.runs() if reruns is not None else ())
    numbers: dict[str, Any] = {r.name: {t.name: [a.__dict__ for a in agreement(t)] for t in r.traces}
                               for r in compared}
    numbers['findings'] = findings_json(groups)
    numbers['explanations'] = [{'run': e.run, 'metric': e.metric, 'A': e.a_label, 'a': a, 'B': e.b_label, 'b': b}
                               for e, a, b in measured]
    (out_dir / 'agreement.json').write_text(json.dumps(numbers, indent=1, default=float), encoding='utf-8')
    return ValidationResult(out_dir / 'report.md', out_dir / 'report.html', runs, measured,
                            time.perf_counter() - start)
