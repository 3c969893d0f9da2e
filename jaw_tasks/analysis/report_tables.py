"""Tables of the report: the runs side by side, one column group per run, as Markdown and HTML.

Muscle activation and force at the start posture, the peak and the end posture; mean absolute
incisor position error per axis; achieved bite force of the clenches; QP health.
"""
from __future__ import annotations

import html
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

from jaw_tasks.analysis.findings import number
from jaw_tasks.core.summary import AXES

if TYPE_CHECKING:
    from jaw_tasks.analysis.report import RunReport

PHASES = ('start', 'peak', 'end')


@dataclass(frozen=True)
class Table:
    """A table: ``groups`` (label, span) over ``columns``; ``rows`` of text; ``note``, a line below the title."""

    title: str
    groups: tuple[tuple[str, int], ...]
    columns: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    note: str = ''

    def markdown(self) -> str:
        """GitHub-flavoured Markdown (a group label prefixes its columns)."""
        header = [self.columns[0]]
        k = 1
        for label, span in self.groups:
            header += [f'{label}: {c}' if c else label for c in self.columns[k:k + span]]
            k += span
        lines = [f'### {self.title}', ''] + ([self.note, ''] if self.note else [])
        lines += ['| ' + ' | '.join(header) + ' |', '|' + '|'.join([':--'] + ['--:'] * (len(header) - 1)) + '|']
        lines += ['| ' + ' | '.join(row) + ' |' for row in self.rows]
        return '\n'.join(lines) + '\n'

    def html(self) -> str:
        """An HTML table with a two-level header."""
        e = html.escape
        groups = ''.join(f'<th colspan="{span}">{e(label)}</th>' for label, span in self.groups)
        columns = ''.join(f'<th>{e(c)}</th>' for c in self.columns[1:])
        body = ''.join('<tr>' + f'<th>{e(row[0])}</th>' + ''.join(f'<td>{e(v)}</td>' for v in row[1:]) + '</tr>'
                       for row in self.rows)
        note = f'<p class="note">{e(self.note)}</p>' if self.note else ''
        return (f'<h3>{e(self.title)}</h3>{note}<table><thead><tr><th rowspan="2">{e(self.columns[0])}</th>'
                f'{groups}</tr><tr>{columns}</tr></thead><tbody>{body}</tbody></table>')


#: Runs per muscle table (six columns each).
MUSCLE_RUNS_PER_TABLE = 2


def _fmt(value: float | None, digits: int) -> str:
    return '–' if value is None else number(value, digits)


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


def _late(summary: dict) -> str:
    late = summary['late_steps']
    return f'{late["count"]} ({late["longest_burst"]})'


def qp_table(runs: Sequence[RunReport]) -> Table:
    """Steps, non-optimal QP solves, held and late steps and the median controller step time per run."""
    rows = (('steps',) + tuple(str(r.summary['n_steps']) for r in runs),
            ('non-optimal QP steps',) + tuple(str(r.summary['qp']['non_optimal_steps']) for r in runs),
            ('held steps',) + tuple(str(r.summary['qp']['held_steps']) for r in runs),
            ('late steps (longest burst)',) + tuple(_late(r.summary) for r in runs),
            ('median controller step (µs)',) + tuple(
                _fmt(1e6 * r.summary['qp']['median_compute_time_s'], 0) for r in runs))
    return Table('Tracking QP', tuple((r.label, 1) for r in runs), ('',) + ('',) * len(runs), rows)
