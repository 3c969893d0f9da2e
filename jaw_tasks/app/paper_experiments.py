"""The paper's set of experiments, end to end: ROS graph runs, bags, capacity search, one report.

:func:`run_experiments` records, through the ROS graph (:func:`jaw_tasks.ros.graph.run_graph`), one bag
per run into ``out_dir/<label>/bag``:

1. the movements REST→OPEN and OPEN→CLOSE;
2. for each clench posture (DEV15, DEV10, IP): the bite-force capacity found with the library
   loop (:func:`jaw_tasks.core.capacity.find_capacity`), then a clench at the capacity and one at the
   paper's target;

3. beyond the paper (issue 27): ``wide_open`` and ``clench_release``, each with the paper's bilateral
   constraints and with one-sided ones (:func:`jaw_tasks.core.one_sided.one_sided`);

and writes the combined report (:func:`jaw_tasks.analysis.report.write_report`) into ``out_dir/report``,
with the capacity search and the one-sided runs' contact forces as extra tables.
"""
from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from jaw_tasks.analysis.report import ReportResult, write_report
from jaw_tasks.analysis.report_tables import Table
from jaw_tasks.app.errors import EXIT_INTERRUPTED, describe, one_line
from jaw_tasks.core.capacity import Capacity, CapacityCriteria, find_capacity
from jaw_tasks.core.errors import InputError, TaskError
from jaw_tasks.core.goals import missed_goals
from jaw_tasks.core.loop import RunConfig
from jaw_tasks.core.one_sided import one_sided
from jaw_tasks.core.output_paths import check_out_dir, output_folder
from jaw_tasks.core.outputs import (
    COMPLETE,
    INCOMPLETE,
    STARTED_REASON,
    write_status,
)
from jaw_tasks.core.summary import summarize
from jaw_tasks.core.tasks import make_task
from jaw_tasks.core.timeseries import TimeSeries

MOVEMENTS = ('rest_to_open', 'open_to_close')
CLENCHES = ('clench_dev15', 'clench_dev10', 'clench_ip')
#: Beyond the paper: tasks whose contacts must open, run bilateral and one-sided.
CONTACT_TASKS = ('wide_open', 'clench_release')
#: Wall-time limit of one graph run, s.
GRAPH_TIMEOUT_S = 300.0
#: A shortened clench ramps its force over at most this fraction of its duration.
SHORT_RAMP_FRACTION = 0.4


def task_options(name: str, duration_s: float | None) -> dict[str, float]:
    """Options of task ``name`` for runs of ``duration_s`` (None: the paper's); a clench's ramp shortened to fit."""
    if duration_s is None:
        return {}
    if name in CLENCHES:
        ramp_s = min(make_task(name).force_ramp_s, SHORT_RAMP_FRACTION * duration_s)
        return {'duration_s': duration_s, 'force_ramp_s': ramp_s}
    return {'duration_s': duration_s}


@dataclass(frozen=True)
class ExperimentsResult:
    """What :func:`run_experiments` produced.

    Attributes
    ----------
    report : ReportResult
        The combined report (``report.html``, ``report.md``).
    bags : dict of str to Path
        Bag per run label.
    capacities : tuple of Capacity
        The capacity search of each clench posture.
    failures : tuple of str
        Runs that failed or did not finish (their bags, if any, are still reported).
    """

    report: ReportResult
    bags: dict[str, Path]
    capacities: tuple[Capacity, ...]
    failures: tuple[str, ...]

    @property
    def ok(self) -> bool:
        """True if every run finished and every bag is in the report."""
        return not self.failures and self.report.ok


def capacity_table(capacities: Sequence[Capacity], criteria: CapacityCriteria = CapacityCriteria()) -> Table:
    """The capacity searches: largest held and smallest failed target, the paper's clench target, trials."""
    rows = []
    for c in capacities:
        paper_N = make_task(c.task_name).bite_force_N
        rows.append((c.task_name, f'{c.capacity_N:.1f}', f'{c.limit_N:.1f}', f'{paper_N:.1f}', str(len(c.trials))))
    columns = ('clench', 'capacity: largest target held (N)', 'smallest target not held (N)',
               "paper's clench target (N), not a capacity", 'trials')
    tolerance = f'{100 * criteria.force_tolerance:g} %'
    note = (f'The search (library loop) counts a clench as held when its bite force stays within {tolerance} of '
            f'the target during the hold, the incisor within {1e3 * criteria.max_incisor_error_m:g} mm and every '
            f'QP is optimal. The capacity run (the ROS graph run at the capacity, "<clench>_capacity") therefore '
            f'holds a mean force up to {tolerance} below the capacity in this row.')
    return Table(f'Bite-force capacity (search resolution {criteria.resolution_N:g} N)',
                 (('capacity search', len(columns) - 1),), columns, tuple(rows), note)


def contact_table(runs: dict[str, TimeSeries]) -> Table:
    """Per run: the smallest force of each constraint, when it first carried none, and the incisor error."""
    rows = []
    for label, series in runs.items():
        force = series['constraint_force_N']
        error_mm = 1e3 * np.linalg.norm(series['incisor_m'] - series['target_incisor_m'], axis=1)
        cells = []
        for name in ('RTMJ', 'RPOST', 'RBITE'):
            if name not in series.constraint_names:
                cells += ['–', '–']
                continue
            column = force[:, series.constraint_names.index(name)]
            late = np.flatnonzero((column == 0.0) & (series['t_s'] >= 0.1))  # after the start's settling
            cells += [f'{column.min():.2f}', f'{series["t_s"][late[0]]:.3f}' if late.size else 'never']
        rows.append((label, *cells, f'{error_mm.max():.2f}', f'{error_mm[-1]:.2f}'))
    columns = ('run', 'RTMJ min (N)', 'RTMJ opens (s)', 'RPOST min (N)', 'RPOST opens (s)', 'RBITE min (N)',
               'RBITE opens (s)', 'incisor error max (mm)', 'end (mm)')
    return Table('Beyond the paper: bilateral vs one-sided joints, wall and bite plane (force < 0: pulling)',
                 (('contact', len(columns) - 1),), columns, tuple(rows))


def _default_progress(message: str) -> None:
    print(message, flush=True)


def run_experiments(out_dir: Path, progress: Callable[[str], None] = _default_progress, *,
                    config: RunConfig | None = None, processes: bool = False,
                    criteria: CapacityCriteria = CapacityCriteria(), overwrite: bool = False,
                    tasks: Sequence[str] | None = None, duration_s: float | None = None) -> ExperimentsResult:
    """Run the paper's experiments through the ROS graph and write the combined report.

    Parameters
    ----------
    out_dir : Path
        Output folder; must not exist or be empty.
    progress : callable
        Receives one line per stage as it starts and ends (default: print).
    config : RunConfig, optional
        Step, models and controller settings (default: the paper's).
    processes : bool
        Run each graph with one process per node (as ``ros2 run``) instead of one process.
    criteria : CapacityCriteria
        When a clench counts as held in the capacity search.
    overwrite : bool
        Replace an earlier ``jaw-lab experiments`` output in ``out_dir``.
    tasks : sequence of str, optional
        Only these of :data:`MOVEMENTS`, :data:`CLENCHES` and :data:`CONTACT_TASKS` (default: all), in
        that order.
    duration_s : float, optional
        Shorten every run (and capacity trial) to this length, s; a clench's force ramp to at
        most :data:`SHORT_RAMP_FRACTION` of it (default: the paper's durations). For a quick look.

    ``out_dir/summary.json`` says ``incomplete`` from the start until every run finished, and
    then names the stage at which an interruption or a failure stopped the experiments.

    An earlier output in ``out_dir`` (``overwrite``) is replaced only when every run finished.

    Raises
    ------
    InputError
        ``out_dir`` is refused (:func:`jaw_tasks.core.output_paths.check_out_dir`).
    """
    every = MOVEMENTS + CLENCHES + CONTACT_TASKS
    unknown = sorted(set(tasks or ()) - set(every))
    if unknown:
        raise InputError(f'tasks: unknown {unknown}; the experiments have {list(every)}')
    movements = [t for t in MOVEMENTS if tasks is None or t in tasks]
    clenches = [t for t in CLENCHES if tasks is None or t in tasks]
    contacts = [t for t in CONTACT_TASKS if tasks is None or t in tasks]
    config = config or RunConfig()
    for name in movements + clenches + contacts:  # refuse a bad duration before anything is written
        make_task(name, config.model, **task_options(name, duration_s)).n_steps(config.h_s)
    check_out_dir(Path(out_dir), 'experiments', overwrite=overwrite)
    with output_folder(Path(out_dir), 'experiments', overwrite=overwrite) as folder:
        result = _run_stages(folder.path, progress, config, processes, criteria, movements, clenches, contacts,
                             duration_s)
        if result.ok:
            folder.commit()
    move = folder.relocated
    report = replace(result.report, markdown=move(result.report.markdown), html=move(result.report.html))
    return replace(result, report=report, bags={k: move(v) for k, v in result.bags.items()})


def _run_stages(out_dir: Path, progress: Callable[[str], None], config: RunConfig, processes: bool,
                criteria: CapacityCriteria, movements: Sequence[str], clenches: Sequence[str],
                contacts: Sequence[str], duration_s: float | None) -> ExperimentsResult:
    """The stages of :func:`run_experiments` writing into the existing folder ``out_dir``."""
    from jaw_tasks.ros.graph import run_graph  # noqa: PLC0415 - rclpy only when the graph runs

    write_status(out_dir, INCOMPLETE, STARTED_REASON)
    n_stages = len(movements) + 3 * len(clenches) + 2 * len(contacts) + 1
    stage = 0
    started = time.perf_counter()

    phase = 'starting'

    def announce(text: str) -> None:
        nonlocal stage, phase
        stage += 1
        phase = text
        progress(f'[{stage}/{n_stages} {time.perf_counter() - started:5.1f} s] {text}')

    bags: dict[str, Path] = {}
    failures: list[str] = []

    warnings: dict[str, list[str]] = {}

    def graph(label: str, task_name: str, options: dict[str, float], capacity_N: float | None = None,
              run_config: RunConfig = config) -> TimeSeries | None:
        announce(f'{label}: ROS graph run')
        try:
            run = run_graph(task_name, run_config, out_dir / label, processes=processes, task_options=options,
                            timeout_s=GRAPH_TIMEOUT_S)
        except TaskError as err:
            failures.append(f'{label}: {err}')
            progress(f'    failed: {err}')
            return None
        bags[label] = run.bag_path
        if run.exit_status == EXIT_INTERRUPTED:  # the graph caught the SIGINT; stop here as well
            raise KeyboardInterrupt
        if run.exit_status != 0:
            errors = '; '.join(map(one_line, run.errors))  # a node's traceback as one line
            failures.append(f'{label}: exit status {run.exit_status}: {errors}')
            progress(f'    failed: {errors}')
        else:
            progress(f'    {run.steps} steps in {run.wall_time_s:.1f} s')
        if run.series is not None:
            task = make_task(task_name, run_config.model, **options)
            missed = missed_goals(summarize(run.series, hold_from_s=task.force_ramp_s if task.is_clench else None),
                                  capacity_N=capacity_N)
            warnings.update({label: missed} if missed else {})
            for warning in missed:
                progress(f'    WARNING: {warning}')
        return run.series

    capacities: list[Capacity] = []
    try:
        for name in movements:
            graph(name, name, task_options(name, duration_s))
        for name in clenches:
            options = task_options(name, duration_s)
            announce(f'{name}: capacity search (library loop)')
            capacity = find_capacity(name, config, criteria, progress=lambda t: progress(
                f'    {t.bite_force_N:7.1f} N: {"held" if t.held else "not held (" + t.reason + ")"}'), at=None,
                **options)
            capacities.append(capacity)
            progress(f'    capacity {capacity.capacity_N:.1f} N ({len(capacity.trials)} trials)')
            if capacity.capacity_N > 0:
                graph(f'{name}_capacity', name, {**options, 'bite_force_N': capacity.capacity_N}, capacity.capacity_N)
            else:
                announce(f'{name}: no force held, no capacity run')
                failures.append(f'{name}: not even the smallest force was held')
            graph(f'{name}_paper', name, options, capacity.capacity_N)
        contact_runs: dict[str, TimeSeries] = {}
        for name in contacts:
            for kind, run_config in (('bilateral', config), ('one_sided', one_sided(config))):
                series = graph(f'{name}_{kind}', name, task_options(name, duration_s), run_config=run_config)
                contact_runs.update({f'{name}_{kind}': series} if series is not None else {})
        announce('report')
        tables = [capacity_table(capacities, criteria)] + ([contact_table(contact_runs)] if contact_runs else [])
        report = write_report(list(bags.values()), out_dir / 'report', labels=list(bags), tables=tables,
                              capacities_N={c.task_name: (c.capacity_N, c.limit_N) for c in capacities})
    except BaseException as err:  # marked, then raised on: jaw_tasks.app.errors prints it
        write_status(out_dir, INCOMPLETE, f'{describe(err)} during stage {stage}/{n_stages} ({phase})',
                     bags={k: str(v) for k, v in bags.items()}, failures=failures)
        raise
    write_status(out_dir, INCOMPLETE if failures else COMPLETE, '; '.join(failures),
                 bags={k: str(v) for k, v in bags.items()}, failures=failures, warnings=warnings,
                 capacities={c.task_name: {'capacity_N': c.capacity_N, 'limit_N': c.limit_N} for c in capacities},
                 report=str(report.markdown))
    progress(f'    {report.html} written; all done in {time.perf_counter() - started:.1f} s')
    return ExperimentsResult(report, bags, tuple(capacities), tuple(failures))
