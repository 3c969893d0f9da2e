"""The report's pages: ``report.html`` (figures embedded) and ``report.md`` (figures linked).

In reading order: the title and contents; the findings (:mod:`jaw_tasks.analysis.findings`), so
the answer of each run is in the first screen; one collapsible section per run
(:func:`run_section_html`: its bag, its summary figure at page width, and its detail figures,
folded, at half width); the tables; the paper's postures (folded).
"""
from __future__ import annotations

import base64
import html
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from jaw_tasks.analysis.findings import FINDINGS_CSS, FindingGroup, findings_html, findings_markdown
from jaw_tasks.analysis.report_figures import FigureData
from jaw_tasks.analysis.report_tables import Table

if TYPE_CHECKING:
    from jaw_tasks.analysis.report import RunReport

TITLE = 'Jaw tracking experiments'
SUMMARY_CAPTION = ('the run at a glance: incisor (or bite force), distance from the target, activations '
                   '(closers solid, lateral pterygoids dash-dot, openers dashed)')
DETAIL_CAPTIONS = ('incisor point: target (dashed) and actual (solid) position and velocity per axis',
                   'activations and forces of the muscles above 1 % activation',
                   'start and end postures (+: incisor, red circle: incisor at IP, grid 10 mm)')
PAPER_CAPTION = 'The paper\'s postures (Figures 2 and 5); + incisor, red circle incisor at IP, grid 10 mm'

REPORT_CSS = ('body{font-family:sans-serif;margin:1em 1.5em;max-width:1400px}h1{font-size:22px;margin:.2em 0}'
              'h2{font-size:18px;margin:.6em 0 .3em}nav{font-size:13px;margin-bottom:.4em}nav a{margin-right:.6em}'
              'table{border-collapse:collapse;margin:.5em 0 1em}th,td{border:1px solid #bbb;padding:2px 6px;'
              'text-align:right}thead th{background:#eee;text-align:center}tbody th{text-align:left}'
              '.error{color:#b00}img{max-width:100%}figure{margin:.3em 0}figcaption{font-size:12px;color:#444}'
              'details{margin:.3em 0}details>summary{cursor:pointer;font-weight:bold}'
              '.details-grid{display:grid;grid-template-columns:1fr 1fr;gap:8px}.note{font-size:13px;color:#333}'
              + FINDINGS_CSS)


def embedded_image(path: Path, caption: str, css_class: str = '') -> str:
    """A ``<figure>`` with the PNG at ``path`` embedded (base64) and its caption."""
    data = base64.b64encode(Path(path).read_bytes()).decode('ascii')
    cls = f' class="{css_class}"' if css_class else ''
    return (f'<figure{cls}><img alt="{html.escape(caption)}" src="data:image/png;base64,{data}">'
            f'<figcaption>{html.escape(caption)}</figcaption></figure>')


def run_anchor(label: str) -> str:
    """The id of a run's section (the findings link to it)."""
    return f'run-{label}'


def _status(run: RunReport) -> str:
    return f'INCOMPLETE: {run.incomplete}' if run.incomplete else 'complete'


def _about(run: RunReport) -> str:
    """The bag, its length and the run's missed goals (:func:`jaw_tasks.core.goals.missed_goals`)."""
    return (f'bag {run.bag}: {run.summary["n_steps"]} steps, {run.summary["duration_s"]:.3f} s'
            + ''.join(f' — WARNING: {w}' for w in run.warnings))


def run_section_html(run: RunReport) -> str:
    """One run's collapsible section: its bag, summary figure and (folded) detail figures."""
    e = html.escape
    details = ''.join(embedded_image(f.path, f'{run.label}: {c}') for f, c in zip(run.figures, DETAIL_CAPTIONS))
    return (f'<details open id="{e(run_anchor(run.label))}" class="run"><summary>{e(run.label)} — {e(_status(run))}'
            f'</summary><p class="note">{e(_about(run))}</p>'
            + embedded_image(run.summary_figure.path, f'{run.label}: {SUMMARY_CAPTION}')
            + f'<details><summary>Detail figures of {e(run.label)}</summary><div class="details-grid">{details}'
              '</div></details></details>')


def _contents(runs: Sequence[RunReport]) -> str:
    links = ['<a href="#findings">Findings</a>', '<a href="#runs">Runs:</a>']
    links += [f'<a href="#{html.escape(run_anchor(r.label))}">{html.escape(r.label)}</a>' for r in runs]
    links += ['<a href="#replay3d">3D replay</a>', '<a href="#tables">Tables</a>',
              '<a href="#paper-postures">Paper postures</a>']
    return '<nav>Contents: ' + ' '.join(links) + '</nav>'


def report_html(runs: Sequence[RunReport], findings: Sequence[FindingGroup], tables: Sequence[Table],
                paper: FigureData, replay: str = '') -> str:
    """The whole ``report.html``; ``replay``: the 3D replay section (``replay3d.replay_section``)."""
    parts = [f'<!DOCTYPE html><html><head><meta charset="utf-8"><title>{TITLE}</title>'
             f'<style>{REPORT_CSS}</style></head><body><h1>{TITLE}</h1>', _contents(runs), findings_html(findings),
             '<h2 id="runs">Runs</h2>'] + [run_section_html(r) for r in runs]
    parts.append(replay)
    parts += ['<h2 id="tables">Tables</h2>'] + [t.html() for t in tables]
    parts += ['<h2 id="paper-postures">Paper postures</h2><details><summary>The paper\'s postures</summary>',
              embedded_image(paper.path, PAPER_CAPTION), '</details></body></html>']
    return '\n'.join(parts)


def report_markdown(runs: Sequence[RunReport], findings: Sequence[FindingGroup], tables: Sequence[Table],
                    paper: FigureData) -> str:
    """The whole ``report.md`` (figures as relative links)."""
    parts = [f'# {TITLE}', '', findings_markdown(findings), '## Runs', '']
    for run in runs:
        parts += [f'### {run.label} ({_status(run)})', '', _about(run), '',
                  f'![{run.label}: {SUMMARY_CAPTION}]({run.summary_figure.path.name})', '']
        parts += [f'![{run.label}: {c}]({f.path.name})\n' for f, c in zip(run.figures, DETAIL_CAPTIONS)]
    parts += ['## Tables', ''] + [t.markdown() for t in tables]
    parts += ['## Paper postures', '', f'![{PAPER_CAPTION}]({paper.path.name})', '']
    return '\n'.join(parts)
