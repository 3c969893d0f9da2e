"""Findings: the short section every report opens with, one line per number and its meaning.

A :class:`Finding` is one line of text with the numbers it states (``values``, SI units or the unit
its key names), so a test can check them against an independent computation and ``summary.json``
can carry them. Findings come in titled :class:`FindingGroup` s (one per run, per posture, ...);
:func:`findings_html` and :func:`findings_markdown` render them the same way in every report
(``jaw-lab report``/``experiments``, ``compare``, ``validate``, ``study-report``): a grid of
compact cards, so the findings of several runs fit in the first screen of the page.
"""
from __future__ import annotations

import html
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

#: Levels of a finding, as they are marked on the page.
INFO, WARNING, PROBLEM = 'info', 'warning', 'problem'
_MARK = {INFO: '', WARNING: '⚠ ', PROBLEM: '✖ '}


@dataclass(frozen=True)
class Finding:
    """One line of a report's findings.

    Attributes
    ----------
    text : str
        The line: a number with its meaning, e.g. ``'RSP saturated (100 %) from 0.431 s'``.
    level : str
        :data:`INFO`, :data:`WARNING` (e.g. tracking left its target) or :data:`PROBLEM` (a run
        stopped, a solve failed).
    values : dict of str to float
        The numbers the line states, keyed with their unit (``'t_s'``, ``'error_mm'``).
    """

    text: str
    level: str = INFO
    values: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class FindingGroup:
    """The findings of one run (or posture, or comparison); ``anchor`` links to its section."""

    title: str
    findings: tuple[Finding, ...]
    anchor: str = ''


FINDINGS_CSS = ('.findings{display:grid;grid-template-columns:repeat(auto-fill,minmax(400px,1fr));gap:6px 14px;'
                'margin:0 0 1em}.findings section{border:1px solid #ccc;border-radius:4px;padding:3px 8px}'
                '.findings h3{font-size:14px;margin:2px 0}.findings ul{margin:0;padding-left:1.1em;font-size:13px;'
                'line-height:1.3}.findings .warning{color:#a35200}.findings .problem{color:#b00;font-weight:bold}')


def findings_html(groups: Sequence[FindingGroup], heading: str = 'Findings') -> str:
    """The findings as an HTML ``<div class="findings">`` of cards under ``<h2 id="findings">``."""
    e = html.escape
    cards = []
    for group in groups:
        title = f'<a href="#{e(group.anchor)}">{e(group.title)}</a>' if group.anchor else e(group.title)
        lines = ''.join(f'<li class="{f.level}" data-finding="1">{_MARK[f.level]}{e(f.text)}</li>'
                        for f in group.findings)
        cards.append(f'<section class="finding-group" data-group="{e(group.title)}"><h3>{title}</h3><ul>{lines}</ul>'
                     '</section>')
    return f'<h2 id="findings">{e(heading)}</h2><div class="findings">{"".join(cards)}</div>'


def findings_markdown(groups: Sequence[FindingGroup], heading: str = 'Findings') -> str:
    """The findings as a Markdown section: a bold title per group, one bullet per finding."""
    parts = [f'## {heading}', '']
    for group in groups:
        parts += [f'**{group.title}**', ''] + [f'- {_MARK[f.level]}{f.text}' for f in group.findings] + ['']
    return '\n'.join(parts)


def findings_json(groups: Sequence[FindingGroup]) -> dict[str, list[dict[str, object]]]:
    """The findings as plain data for ``summary.json``: per group title, each line's text, level and values."""
    return {g.title: [{'text': f.text, 'level': f.level, 'values': f.values} for f in g.findings] for g in groups}


def number(value: float, digits: int) -> str:
    """``value`` with ``digits`` decimals, never ``-0.0`` (a rounded zero keeps no sign); ``–`` if not finite."""
    if not math.isfinite(value):
        return '–'
    text = f'{value:.{digits}f}'
    return text[1:] if text.startswith('-') and float(text) == 0 else text
