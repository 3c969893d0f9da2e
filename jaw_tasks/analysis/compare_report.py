"""The comparison of two experiments folders as files: ``compare.md``, ``compare.html``, a figure, ``summary.json``.

:func:`write_comparison` reads both folders (:func:`jaw_tasks.analysis.compare.load_experiments`),
builds the findings (:func:`comparison_findings`: each folder's state and problems, the fit to the
paper's Table 2, the capacities side by side; on top of both pages) and the tables
(:func:`~jaw_tasks.analysis.compare.comparison_tables`) and writes, into a new or empty folder:
``compare.md`` (the figure as a relative link), ``compare.html`` (the figure embedded),
``hinge_columns.png`` (Table 2's five columns: the paper's activations next to A's and B's) and
``summary.json`` (every number, and ``status``). Each file is written under a temporary name and
renamed when complete.
"""
from __future__ import annotations

import html
import re
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from jaw_tasks.analysis.compare import (
    CLENCHES,
    COLUMN_TITLES,
    RUNS,
    Experiments,
    comparison_numbers,
    comparison_tables,
    load_experiments,
)
from jaw_tasks.analysis.findings import (
    INFO,
    PROBLEM,
    Finding,
    FindingGroup,
    findings_html,
    findings_json,
    findings_markdown,
    number,
)
from jaw_tasks.analysis.report_page import REPORT_CSS, embedded_image
from jaw_tasks.analysis.report_tables import Table
from jaw_tasks.core.errors import InputError
from jaw_tasks.core.observations import COLUMNS, column_fit, load_hinge_observations
from jaw_tasks.core.output_paths import check_out_dir, output_folder
from jaw_tasks.core.outputs import COMPLETE, INCOMPLETE, write_status, write_text_atomic
from jaw_tasks.core.tasks import PAPER_BITE_FORCE_N

FIGURE = 'hinge_columns.png'
_TITLE = 'Two experiments side by side'


@dataclass(frozen=True)
class ComparisonResult:
    """What :func:`write_comparison` wrote; ``problems``: runs missing, unreadable or incomplete."""

    markdown: Path
    html: Path
    summary_json: Path
    figure: Path
    experiments: tuple[Experiments, Experiments]
    problems: tuple[str, ...]

    @property
    def ok(self) -> bool:
        """True if both folders were complete and every run was read."""
        return not self.problems


def default_labels(a: Path, b: Path) -> tuple[str, str]:
    """The folders' names, or ``A`` and ``B`` where they are equal."""
    names = (Path(a).resolve().name, Path(b).resolve().name)
    return ('A', 'B') if names[0] == names[1] else names


def write_comparison(a_dir: Path, b_dir: Path, out_dir: Path, *, labels: Sequence[str] | None = None,
                     overwrite: bool = False) -> ComparisonResult:
    """Compare two ``jaw-lab experiments`` folders and write the comparison into ``out_dir``.

    Parameters
    ----------
    a_dir, b_dir : Path
        The experiments folders (A first: differences are B − A).
    out_dir : Path
        Output folder; must be new or empty unless ``overwrite``.
    labels : sequence of 2 str, optional
        Names of A and B in the tables (default: :func:`default_labels`).
    overwrite : bool
        Replace an earlier comparison in ``out_dir`` once the new one is complete
        (:func:`jaw_tasks.core.output_paths.output_folder`).

    Raises
    ------
    InputError
        A folder is not an experiments folder; ``labels`` are not two different names of letters,
        digits, ``_.-`` and spaces; ``out_dir`` is refused (checked before the folders are read).
    """
    names = tuple(labels) if labels is not None else default_labels(a_dir, b_dir)
    if len(names) != 2 or names[0] == names[1] or not all(re.fullmatch(r'[\w .-]{1,40}', n) for n in names):
        raise InputError(f'compare: --labels must be two different names (letters, digits, _ . - and spaces, '
                         f'at most 40 characters), got {list(names)}')
    check_out_dir(out_dir, 'compare', overwrite=overwrite, inputs=(a_dir, b_dir))
    a, b = load_experiments(a_dir, names[0]), load_experiments(b_dir, names[1])
    with output_folder(out_dir, 'compare', overwrite=overwrite, inputs=(a_dir, b_dir)) as folder:
        result = _write_files(a, b, names, folder.path)
        if result.ok:
            folder.commit()
    move = folder.relocated
    return replace(result, markdown=move(result.markdown), html=move(result.html),
                   summary_json=move(result.summary_json), figure=move(result.figure))


def _write_files(a: Experiments, b: Experiments, names: tuple[str, ...], out_dir: Path) -> ComparisonResult:
    """The comparison of ``a`` and ``b`` written into the existing folder ``out_dir``."""
    write_status(out_dir, INCOMPLETE, 'the comparison is being written (or its writer was stopped)')
    tables = comparison_tables(a, b)
    figure = plot_hinge_columns(a, b, out_dir / FIGURE)
    problems = a.problems + b.problems
    findings = comparison_findings(a, b)
    markdown = write_text_atomic(out_dir / 'compare.md', _markdown(a, b, tables, findings))
    page = write_text_atomic(out_dir / 'compare.html', _html(a, b, tables, findings, figure))
    summary = write_status(out_dir, COMPLETE, labels=list(names), problems=list(problems),
                           findings=findings_json(findings), **comparison_numbers(a, b))
    return ComparisonResult(markdown, page, summary, figure, (a, b), problems)


def comparison_findings(a: Experiments, b: Experiments) -> list[FindingGroup]:
    """The comparison's findings: each folder's state, the fit to the paper's Table 2, capacities A, B and B − A."""
    observed = load_hinge_observations()
    state = tuple(Finding(f'{e.label}: {e.status}, {len(e.runs)} of {len(RUNS)} runs read', INFO) for e in (a, b))
    state += tuple(Finding(p, PROBLEM) for p in a.problems + b.problems)
    fits = []
    for e in (a, b):
        if e.hinge is None:
            fits.append(Finding(f'{e.label}: no REST→OPEN and OPEN→CLOSE runs, no fit to Table 2', PROBLEM))
            continue
        fit = column_fit(observed, e.hinge)
        fits.append(Finding(f'{e.label}: RMS activation difference from the paper\'s Table 2 '
                            f'{number(fit.objective(), 1)} pp over its {len(COLUMNS)} columns',
                            INFO, {'objective_pp': fit.objective()}))
    capacities = []
    for posture, task in CLENCHES:
        ca, cb = a.capacities_N.get(task), b.capacities_N.get(task)
        if ca is None or cb is None:
            capacities.append(Finding(f'{posture}: capacity missing in {a.label if ca is None else b.label}', PROBLEM))
            continue
        capacities.append(Finding(f'{posture}: capacity {a.label} {number(ca, 1)} N, {b.label} {number(cb, 1)} N '
                                  f'(B − A {number(cb - ca, 1)} N); the paper reports none, only its clench target '
                                  f'{number(PAPER_BITE_FORCE_N[posture], 0)} N', INFO, {'a_N': ca, 'b_N': cb}))
    return [FindingGroup('Folders', state), FindingGroup('Movements against the paper', tuple(fits)),
            FindingGroup('Bite-force capacity per posture', tuple(capacities))]


def plot_hinge_columns(a: Experiments, b: Experiments, out_png: Path) -> Path:
    """Table 2's five columns as bars per muscle: the paper, A and B (activation, %)."""
    observed = load_hinge_observations()
    fig = Figure(figsize=(14.0, 3.2), dpi=100)  # the page's width
    FigureCanvasAgg(fig)  # the figure's canvas: it draws without pyplot
    axes = fig.subplots(1, len(COLUMNS), sharey=True)
    x = np.arange(len(observed.names))
    series = [('paper', observed.activation, '#444444')]
    series += [(e.label, e.hinge.rows(observed.names).activation, color)
               for e, color in ((a, '#1f77b4'), (b, '#d62728')) if e.hinge is not None]
    width = 0.8 / len(series)
    for j, (ax, column) in enumerate(zip(axes, COLUMNS)):
        for k, (label, values, color) in enumerate(series):
            ax.bar(x + (k - (len(series) - 1) / 2) * width, 100 * values[:, j], width, label=label, color=color)
        ax.set_title(COLUMN_TITLES[column], fontsize=9)
        ax.set_xticks(x, observed.names, rotation=90, fontsize=7)
    axes[0].set_ylabel('activation (%)')
    axes[-1].legend(fontsize=7, loc='upper left', bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)  # outside the bars
    fig.subplots_adjust(left=0.06, right=0.93, bottom=0.22, top=0.88, wspace=0.08)
    fig.savefig(out_png, format='png')
    return out_png


def _markdown(a: Experiments, b: Experiments, tables: list[Table], findings: list[FindingGroup]) -> str:
    parts = [f'# {_TITLE}: {a.label} and {b.label}', '', 'Differences are B − A '
             f'({b.label} − {a.label}); Table 2 also against the paper (Stavness et al. 2010).', '']
    parts += [findings_markdown(findings)]
    parts += ['', f'![Table 2 columns: the paper, {a.label} and {b.label}]({FIGURE})', '', '## Tables', '']
    parts += [t.markdown() for t in tables]
    return '\n'.join(parts)


def _html(a: Experiments, b: Experiments, tables: list[Table], findings: list[FindingGroup], figure: Path) -> str:
    e = html.escape
    parts = [f'<!DOCTYPE html><html><head><meta charset="utf-8"><title>{_TITLE}</title>'
             f'<style>{REPORT_CSS}</style></head><body><h1>{e(_TITLE)}: {e(a.label)} and {e(b.label)}</h1>',
             f'<p>Differences are B − A ({e(b.label)} − {e(a.label)}); Table 2 also against the paper.</p>',
             findings_html(findings)]
    parts += [embedded_image(figure, f'Table 2 columns: the paper, {a.label} and {b.label} (activation, %)'),
              '<h2>Tables</h2>']
    parts += [t.html() for t in tables] + ['</body></html>']
    return '\n'.join(parts)
