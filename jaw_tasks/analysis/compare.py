"""Two runs of ``jaw-lab experiments`` side by side, with their differences (``jaw-lab compare A B``).

:func:`load_experiments` reads an experiments folder: its ``summary.json`` (status, bag per run,
bite-force capacities) and every bag (:func:`jaw_tasks.analysis.series.series_from_bag`), each run
summarised as the report does (:func:`jaw_tasks.core.summary.summarize`, the clench hold from the
force target). :func:`comparison_tables` puts two such folders side by side, B − A in every table:

* the paper's Table 2 hinge columns (REST, peak REST→OPEN, OPEN, peak OPEN→CLOSE, CLOSE: first
  step, maximum, last step of the movements, :func:`jaw_tasks.core.observations.hinge_columns`):
  activation (%) of the reported muscles, the paper's value, A, B and each one's difference from the
  paper, and per column the RMS difference (pp) and cosine (:func:`~jaw_tasks.core.observations.column_fit`);
* the clench activations at DEV15, DEV10 and IP (the clench at the paper's target, at its end);
* the bite-force capacity of each posture (the experiments' library search) and the paper's target;
* the tracking errors (mean |incisor position error| per axis, mm) of every run;
* the joint force (RTMJ constraint force: largest and at the end, N) of every run.

A run missing from a folder, a bag that cannot be read, a folder whose ``summary.json`` says
``incomplete``: the comparison is written with '–' for what is missing, and the problem is listed
in it (and :attr:`Comparison.problems` is not empty, so the command exits 1).
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from jaw_tasks.analysis.findings import number
from jaw_tasks.analysis.report import hold_from_s
from jaw_tasks.analysis.report_tables import Table
from jaw_tasks.analysis.series import series_from_bag
from jaw_tasks.bag.status import incomplete_reason
from jaw_tasks.core.errors import InputError, TaskError
from jaw_tasks.core.observations import COLUMNS, HingeColumns, column_fit, hinge_columns, load_hinge_observations
from jaw_tasks.core.outputs import SUMMARY_FILE
from jaw_tasks.core.summary import AXES, summarize
from jaw_tasks.core.tasks import make_task

#: The clenches of the experiments, by posture.
CLENCHES = (('DEV15', 'clench_dev15'), ('DEV10', 'clench_dev10'), ('IP', 'clench_ip'))
#: The runs of the experiments, in their order.
RUNS = ('rest_to_open', 'open_to_close') + tuple(f'{t}_{k}' for _, t in CLENCHES for k in ('capacity', 'paper'))
#: The constraint whose force is the joint force.
JOINT = 'RTMJ'
COLUMN_TITLES = dict(zip(COLUMNS, ('REST', 'peak REST→OPEN', 'OPEN', 'peak OPEN→CLOSE', 'CLOSE')))


@dataclass(frozen=True)
class RunData:
    """One run of an experiments folder: its summary (as the report's) and its joint force, N."""

    summary: dict[str, Any]
    joint_force_N: dict[str, float]
    incomplete: str = ''


@dataclass(frozen=True)
class Experiments:
    """An experiments folder, read: ``runs`` by run label, ``problems`` what is missing or incomplete."""

    label: str
    folder: Path
    status: str
    capacities_N: dict[str, float]
    runs: dict[str, RunData]
    hinge: HingeColumns | None
    problems: tuple[str, ...] = field(default=())


def load_experiments(folder: Path, label: str) -> Experiments:
    """Read a ``jaw-lab experiments`` output folder.

    Raises
    ------
    InputError
        ``folder`` has no ``summary.json`` of an experiments run (no ``bags``), or it is unreadable.
    """
    folder = Path(folder)
    try:
        record = json.loads((folder / SUMMARY_FILE).read_text(encoding='utf-8'))
    except (OSError, json.JSONDecodeError) as err:
        raise InputError(f'{folder}: not a jaw-lab experiments folder ({SUMMARY_FILE}: {err})') from None
    if not isinstance(record, dict) or not isinstance(record.get('bags'), dict):
        raise InputError(f'{folder / SUMMARY_FILE}: not the summary of jaw-lab experiments (no "bags")')
    problems = [f'{label}: summary.json says {record.get("status")}: {record.get("reason", "")}']\
        if record.get('status') != 'complete' else []
    runs: dict[str, RunData] = {}
    series = {}
    for run in RUNS:
        if run not in record['bags']:
            problems.append(f'{label}: no {run} run')
            continue
        bag = Path(record['bags'][run])
        bag = bag if bag.exists() else folder / run / 'bag'  # the folder was moved
        try:
            series[run] = series_from_bag(bag)
        except TaskError as err:
            problems.append(f'{label}: {run}: {err}')
            continue
        s = series[run]
        joint = s['constraint_force_N'][:, s.constraint_names.index(JOINT)]
        reason = incomplete_reason(bag)
        if reason:
            problems.append(f'{label}: {run}: incomplete: {reason}')
        runs[run] = RunData(summarize(s, hold_from_s=hold_from_s(s)),
                            {'max': float(joint.max()), 'end': float(joint[-1])}, reason)
    hinge = hinge_columns(series['rest_to_open'], series['open_to_close']) \
        if {'rest_to_open', 'open_to_close'} <= set(series) else None
    capacities = {name: float(c['capacity_N']) for name, c in (record.get('capacities') or {}).items()}
    return Experiments(label, folder, str(record.get('status')), capacities, runs, hinge, tuple(problems))


def _num(value: float | None, digits: int = 1, signed: bool = False) -> str:
    """``value`` rounded (never ``-0.0``), with its sign if ``signed``; ``–`` for none."""
    text = '–' if value is None else number(value, digits)
    return f'+{text}' if signed and text[0] not in '-–' else text


def _diff(a: float | None, b: float | None) -> float | None:
    return None if a is None or b is None else b - a


def _ab(title: str, first: str, rows: list[tuple[str, float | None, float | None]], a: str, b: str,
        unit: str, digits: int = 1, extra: tuple[str, list[float | None]] | None = None) -> Table:
    """A table ``first | A | B | B - A`` (and an extra column), one row per ``(name, a, b)``."""
    columns = (first, unit, unit, unit) + (('',) if extra else ())
    groups = ((a, 1), (b, 1), (f'{b} − {a}', 1)) + (((extra[0], 1),) if extra else ())
    out = []
    for i, (name, x, y) in enumerate(rows):
        row = (name, _num(x, digits), _num(y, digits), _num(_diff(x, y), digits, signed=True))
        out.append(row + ((_num(extra[1][i], digits),) if extra else ()))
    return Table(title, groups, columns, tuple(out))


def hinge_tables(a: Experiments, b: Experiments) -> list[Table]:
    """Table 2: per column, the paper's activation (%), A's and B's and their differences from the paper."""
    observed = load_hinge_observations()
    names = observed.names
    pred = [e.hinge.rows(names).activation if e.hinge is not None else None for e in (a, b)]

    def pct(p: np.ndarray | None, i: int, j: int) -> float | None:
        return None if p is None else 100 * float(p[i, j])
    tables = []
    for j, column in enumerate(COLUMNS):
        rows = []
        for i, name in enumerate(names):
            paper = 100 * observed.activation[i, j]
            va, vb = pct(pred[0], i, j), pct(pred[1], i, j)
            rows.append((name, _num(paper), _num(va), _num(vb), _num(_diff(paper, va), signed=True),
                         _num(_diff(paper, vb), signed=True)))
        tables.append(Table(f'Table 2, {COLUMN_TITLES[column]}: activation (%) against the paper',
                            (('paper', 1), (a.label, 1), (b.label, 1), (f'{a.label} − paper', 1),
                             (f'{b.label} − paper', 1)), ('muscle', '%', '%', '%', 'pp', 'pp'), tuple(rows)))
    fits = {e.label: column_fit(observed, e.hinge) if e.hinge is not None else None for e in (a, b)}
    rows = []
    for j, column in enumerate(COLUMNS):
        values = [(f.rms_pp[j] if f else None, f.cosine[j] if f else None) for f in (fits[a.label], fits[b.label])]
        rows.append((COLUMN_TITLES[column], _num(values[0][0]), _num(values[1][0]),
                     _num(_diff(values[0][0], values[1][0]), signed=True), _num(values[0][1], 2),
                     _num(values[1][1], 2)))
    objective = [f.objective() if f else None for f in (fits[a.label], fits[b.label])]
    rows.append(('all five (RMS of the columns)', _num(objective[0]), _num(objective[1]),
                 _num(_diff(*objective), signed=True), '', ''))
    tables.append(Table('Table 2: fit to the paper per column (RMS difference, pp; cosine of the patterns)',
                        (('RMS', 3), ('cosine', 2)),
                        ('column', a.label, b.label, f'{b.label} − {a.label}', a.label, b.label), tuple(rows)))
    return tables


def _get(e: Experiments, run: str, *keys: str) -> float | None:
    node: Any = e.runs[run].summary if run in e.runs else None
    for key in keys:
        node = node.get(key) if isinstance(node, dict) else None
    return None if node is None else float(node)


def clench_tables(a: Experiments, b: Experiments) -> list[Table]:
    """Per posture: the activation (%) of every muscle at the end of the clench at the paper's target."""
    tables = []
    for posture, task in CLENCHES:
        run = f'{task}_paper'
        names = list(dict.fromkeys(n for e in (a, b) if run in e.runs for n in e.runs[run].summary['muscles']))
        rows = [(n, _get(a, run, 'muscles', n, 'end', 'activation_pct'), _get(b, run, 'muscles', n, 'end',
                                                                               'activation_pct')) for n in names]
        rows.append(('bite force, hold mean (N)', _get(a, run, 'bite_force_N', 'hold_mean'),
                     _get(b, run, 'bite_force_N', 'hold_mean')))
        target = make_task(task).bite_force_N
        tables.append(_ab(f'Clench at {posture} ({target:.0f} N, the paper\'s target): activation (%) at the end',
                          'muscle', rows, a.label, b.label, '%'))
    return tables


def capacity_table(a: Experiments, b: Experiments) -> Table:
    """Bite-force capacity by posture (N), with the paper's target."""
    rows = [(posture, a.capacities_N.get(task), b.capacities_N.get(task)) for posture, task in CLENCHES]
    paper = [make_task(task).bite_force_N for _, task in CLENCHES]
    return _ab('Bite-force capacity by posture (N; library search: force within 2 %, incisor within 0.5 mm)',
               'posture', rows, a.label, b.label, 'N', extra=('paper target (N)', list(paper)))


def tracking_table(a: Experiments, b: Experiments) -> Table:
    """Mean |incisor position error| per axis of every run (mm)."""
    rows = [(f'{run} {axis.split()[0]}', _get(a, run, 'incisor_error_mm', 'mean_abs', axis),
             _get(b, run, 'incisor_error_mm', 'mean_abs', axis)) for run in RUNS for axis in AXES]
    return _ab('Tracking: mean |incisor position error| (mm), per run and axis (x left, y posterior, z superior)',
               'run, axis', rows, a.label, b.label, 'mm', digits=4)


def joint_table(a: Experiments, b: Experiments) -> Table:
    """The RTMJ constraint force of every run: largest and at the end (N)."""
    def force(e: Experiments, run: str, key: str) -> float | None:
        return e.runs[run].joint_force_N[key] if run in e.runs else None
    rows = [(f'{run} {key}', force(a, run, key), force(b, run, key)) for run in RUNS for key in ('max', 'end')]
    return _ab(f'Joint force ({JOINT} constraint, N): largest over the run and at its end', 'run', rows,
               a.label, b.label, 'N')


def comparison_tables(a: Experiments, b: Experiments) -> list[Table]:
    """Every table of the comparison, in the report's order."""
    return [*hinge_tables(a, b), *clench_tables(a, b), capacity_table(a, b), tracking_table(a, b), joint_table(a, b)]


def comparison_numbers(a: Experiments, b: Experiments) -> dict[str, Any]:
    """The numbers of the comparison as plain data (for ``summary.json``)."""
    observed = load_hinge_observations()
    out: dict[str, Any] = {}
    for e in (a, b):
        fit = column_fit(observed, e.hinge) if e.hinge is not None else None
        out[e.label] = {
            'folder': str(e.folder), 'status': e.status, 'capacities_N': e.capacities_N,
            'hinge_activation_pct': None if e.hinge is None else {
                n: (100 * e.hinge.rows(observed.names).activation[i]).tolist() for i, n in enumerate(observed.names)},
            'hinge_fit': None if fit is None else {**fit.as_dict(), 'objective_pp': fit.objective()},
            'runs': {run: {'summary': d.summary, 'joint_force_N': d.joint_force_N, 'incomplete': d.incomplete}
                     for run, d in e.runs.items()}}
    return out
