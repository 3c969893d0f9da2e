"""Paper-style report of recorded runs: reads the bags and writes the Markdown, HTML and JSON files.

:func:`write_report` reads bags (no ROS graph needed), rebuilds each run's time series
(:func:`jaw_tasks.analysis.series.series_from_bag`), summarises it with
:func:`jaw_tasks.core.summary.summarize` and writes into one folder:

* ``report.md`` (figures as relative PNG links) and ``report.html`` (figures embedded as
  base64 PNG; :mod:`jaw_tasks.analysis.report_page`): first the findings, computed from the data
  (:mod:`jaw_tasks.analysis.run_findings`: complete or stopped, where tracking left its target,
  saturated muscles, bite force, QP), then one section per run with its summary figure
  (``<run>_summary.png``), then the tables that put the runs side by side, one column group per
  bag: per muscle, activation (%) and force (N) at the start posture, the peak and the end
  posture; mean absolute incisor position error per axis (mm); achieved bite force of the
  clenches (N); QP health;
* per run, folded in its section, like the paper's Figures 3 and 4: ``<run>_incisor.png``
  (target dashed, actual solid position and velocity of the incisor point per axis) and
  ``<run>_muscles.png`` (activations and forces of the muscles above 1 % activation at some
  time), and ``<run>_postures.png`` (start and end postures, views like Figure 2);
* once, ``paper_postures.png``: every posture of the paper;
* ``summary.json``: the summaries and the findings as numbers, and the report's ``status``.

The output folder must be new or empty (``overwrite=True`` replaces an earlier report); each file
is written under a temporary name and renamed when complete. A run that did not finish (its bag
unclosed, marked incomplete, or in a run folder whose ``summary.json`` says so,
:func:`jaw_tasks.bag.status.incomplete_reason`) is reported with INCOMPLETE and the reason.

A bag that cannot be read (truncated, corrupt) is reported in the report and on stderr with a
message naming the file; the other bags are still reported.

Speed: the paper's postures (the slowest figure, ~1.6 s) can be drawn in a forked process while
the bags are read (``fork=True``, what ``jaw-lab report`` does).

The figures are drawn by :mod:`jaw_tasks.analysis.report_figures`, the tables built by
:mod:`jaw_tasks.analysis.report_tables`; this module reads the bags and writes the files.
"""
from __future__ import annotations

import re
import sys
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from contextlib import nullcontext
from dataclasses import dataclass, replace
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np

from jaw_tasks.analysis.findings import PROBLEM, Finding, FindingGroup, findings_json
from jaw_tasks.analysis.replay3d import replay_section
from jaw_tasks.analysis.report_figures import (
    FigureData,
    plot_incisor,
    plot_muscles,
    plot_paper_postures,
    plot_start_end_postures,
)
from jaw_tasks.analysis.report_page import report_html, report_markdown, run_anchor
from jaw_tasks.analysis.report_tables import (
    Table,
    bite_table,
    error_table,
    muscle_tables,
    qp_table,
)
from jaw_tasks.analysis.run_findings import capacity_findings, node_errors, run_findings
from jaw_tasks.analysis.series import series_cut_at_end
from jaw_tasks.analysis.summary_figure import plot_run_summary
from jaw_tasks.bag.reader import read_bag
from jaw_tasks.bag.status import incomplete_reason
from jaw_tasks.core.errors import TaskError
from jaw_tasks.core.goals import missed_goals
from jaw_tasks.core.output_paths import OutputFolder, output_folder
from jaw_tasks.core.outputs import (
    COMPLETE,
    INCOMPLETE,
    write_status,
    write_text_atomic,
)
from jaw_tasks.core.summary import summarize
from jaw_tasks.core.tasks import BITE_CONSTRAINT
from jaw_tasks.core.timeseries import TimeSeries


@dataclass(frozen=True)
class RunReport:
    """One bag's part of the report."""

    label: str
    bag: Path
    series: TimeSeries
    hold_from_s: float | None
    summary: dict[str, Any]
    figures: tuple[FigureData, ...]
    """The detail figures: incisor, muscles, start and end postures."""
    summary_figure: FigureData
    """The run at a glance (:func:`jaw_tasks.analysis.summary_figure.plot_run_summary`)."""
    findings: tuple[Finding, ...]
    """The run's findings (:func:`jaw_tasks.analysis.run_findings.run_findings`)."""
    incomplete: str = ''
    """Why the run did not finish ('' if it did)."""
    warnings: tuple[str, ...] = ()
    """Missed goals (:func:`jaw_tasks.core.goals.missed_goals`)."""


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


# --------------------------------------------------------------------------- report


def bag_labels(bags: Sequence[Path]) -> list[str]:
    """Unique, file-name-safe labels: the bag's name, prefixed by its folder's where names repeat.

    ``out/clench_ip/bag`` and ``out/rest_to_open/bag`` (how ``jaw-lab run`` names them) become
    ``clench_ip_bag`` and ``rest_to_open_bag``.
    """
    names = [(bag.stem if bag.suffix == '.mcap' else bag.name) or 'bag' for bag in bags]
    labels: list[str] = []
    for bag, stem in zip(bags, names):
        name = f'{bag.resolve().parent.name}_{stem}' if names.count(stem) > 1 else stem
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
    contents = read_bag(bag)
    series, cut = series_cut_at_end(contents)
    incomplete = incomplete_reason(bag)
    if cut:  # a run stopped in its last step(s): the complete steps, marked
        truncated = f'truncated: the last {cut} of {series.n + cut} recorded steps lack messages; {series.n} reported'
        incomplete = f'{incomplete}; {truncated}' if incomplete else truncated
    hold = hold_from_s(series)
    figures = (plot_incisor(series, out_dir / f'{label}_incisor.png', label),
               plot_muscles(series, out_dir / f'{label}_muscles.png', label),
               plot_start_end_postures(series, out_dir / f'{label}_postures.png'))
    summary = summarize(series, hold_from_s=hold)
    return RunReport(label, bag, series, hold, summary, figures,
                     plot_run_summary(series, out_dir / f'{label}_summary.png', label),
                     run_findings(series, summary, hold_from_s=hold, incomplete=incomplete,
                                  errors=node_errors(contents)),
                     incomplete, tuple(missed_goals(summary)))


def _stderr(message: str) -> None:
    print(message, file=sys.stderr)


def write_report(bags: Sequence[Path], out_dir: Path, *, labels: Sequence[str] | None = None,
                 tables: Sequence[Table] = (),
                 capacities_N: Mapping[str, tuple[float, float]] | None = None, warn: Callable[[str], None] = _stderr,
                 fork: bool = False, overwrite: bool = False) -> ReportResult:
    """Write the report of ``bags`` into ``out_dir`` (created if needed); see the module docstring.

    Parameters
    ----------
    bags : sequence of Path
        Bag folders or ``.mcap`` files; one column group each, in this order.
    out_dir : Path
        Output folder; must be new or empty unless ``overwrite``.
    labels : sequence of str, optional
        Column-group and figure names, one per bag, unique and file-name-safe (default:
        :func:`bag_labels`).
    tables : sequence of Table
        More tables, put after the standard ones (e.g. the capacity search of the experiments).
    capacities_N : mapping, optional
        The experiments' capacity searches: clench task (``clench_dev15``) -> (largest force held,
        smallest not held), N; their findings (:func:`jaw_tasks.analysis.run_findings.capacity_findings`)
        come before the runs'.
    warn : callable
        Receives one line per bag that cannot be read (default: print to stderr).
    fork : bool
        Draw the paper's postures (the slowest figure) in a forked process while the bags are
        read. Forking is safe only in a process that has not started DDS (``jaw-lab report``).
    overwrite : bool
        Replace an earlier report in ``out_dir``, once the new one has read every bag
        (:func:`jaw_tasks.core.output_paths.output_folder`; an input is never deleted).

    Raises
    ------
    TaskError
        ``labels`` do not match ``bags`` or are not unique, file-name-safe names; ``InputError`` if
        ``out_dir`` is refused (:func:`jaw_tasks.core.output_paths.check_out_dir`).
    """
    out_dir = Path(out_dir)
    bags = [Path(b) for b in bags]
    labels = bag_labels(bags) if labels is None else list(labels)
    if len(labels) != len(bags) or len(set(labels)) != len(labels) or any(
            not re.fullmatch(r'[A-Za-z0-9_.-]+', label) for label in labels):
        raise TaskError(f'report: labels {labels} must be unique file-name-safe names, one per bag')
    with output_folder(out_dir, 'report', overwrite=overwrite, inputs=bags) as folder:
        result = _write_files(bags, labels, folder.path, tables, capacities_N, warn, fork)
        if result.ok:
            folder.commit()
    return _relocated(result, folder)


def _relocated(result: ReportResult, folder: OutputFolder) -> ReportResult:
    """``result`` with its paths where the files are once ``folder`` is committed or kept."""
    move = folder.relocated
    runs = tuple(replace(r, figures=tuple(replace(f, path=move(f.path)) for f in r.figures),
                         summary_figure=replace(r.summary_figure, path=move(r.summary_figure.path)))
                 for r in result.runs)
    return replace(result, markdown=move(result.markdown), html=move(result.html),
                   summary_json=move(result.summary_json), runs=runs,
                   figures=tuple(replace(f, path=move(f.path)) for f in result.figures))


def _write_files(bags: list[Path], labels: list[str], out_dir: Path, tables: Sequence[Table],
                 capacities_N: Mapping[str, tuple[float, float]] | None, warn: Callable[[str], None],
                 fork: bool) -> ReportResult:
    """The report files of ``bags`` written into the existing folder ``out_dir``."""
    write_status(out_dir, INCOMPLETE, 'the report is being written (or its writer was stopped)')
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
    extra = [capacity_findings(capacities_N, {r.label: r.summary for r in runs})] if capacities_N else []
    groups = report_findings(runs, errors, extra)
    markdown = write_text_atomic(out_dir / 'report.md', report_markdown(runs, groups, tables, paper))
    page = write_text_atomic(out_dir / 'report.html', report_html(runs, groups, tables, paper,
                                                                  replay_section({r.label: r.series for r in runs})))
    summary_json = write_status(out_dir, COMPLETE, runs={
        r.label: {'bag': str(r.bag), 'hold_from_s': r.hold_from_s, 'incomplete': r.incomplete,
                  'warnings': list(r.warnings), **r.summary}
        for r in runs}, errors={str(b): m for b, m in errors.items()}, findings=findings_json(groups))
    figures = tuple(f for r in runs for f in (r.summary_figure, *r.figures)) + (paper,)
    return ReportResult(markdown, page, summary_json, tuple(runs), errors, figures)


def report_findings(runs: Sequence[RunReport], errors: dict[Path, str],
                    extra: Sequence[FindingGroup] = ()) -> list[FindingGroup]:
    """The report's findings: the unreadable bags, then ``extra``, then one group per run."""
    unreadable = [FindingGroup('Errors: unreadable bags', tuple(Finding(f'{bag}: {message}', PROBLEM)
                                                         for bag, message in errors.items()))] if errors else []
    return unreadable + list(extra) + [FindingGroup(r.label, r.findings, run_anchor(r.label)) for r in runs]
