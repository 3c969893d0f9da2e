"""One run of a study on a worker: the library loop or a capacity search, reduced to one table row.

:func:`execute_run` never raises for a failing run: the error (its type and message) goes into the
row's ``error`` with ``status = 'failed'`` and every metric NaN, so the study goes on.
"""
from __future__ import annotations

import json
import math
import shutil
import time
import traceback
from pathlib import Path
from typing import Any

import numpy as np

from jaw_tasks.core.capacity import find_capacity
from jaw_tasks.core.errors import TaskError
from jaw_tasks.core.loop import RunConfig, run_task
from jaw_tasks.core.summary import AXES, summarize
from jaw_tasks.core.tasks import Task, clench, make_task
from jaw_tasks.core.timeseries import TimeSeries
from jaw_tasks.study.noise import with_target_noise
from jaw_tasks.study.spec import RunSpec

#: An activation at or above this counts as saturated.
SATURATION = 0.999
AXIS_KEYS = ('x', 'y', 'z')


def _task(run: RunSpec, config: RunConfig, **options: float) -> Task:
    spec = run.task
    if spec.posture:
        from jaw_tasks.study.postures import grid_posture  # noqa: PLC0415

        return clench(grid_posture(**spec.posture), config.model, **{**spec.options, **options})
    return make_task(spec.task, config.model, **{**spec.options, **options})


def _record(run: RunSpec, config: RunConfig, task: Task, series: TimeSeries, out_dir: Path) -> dict[str, Any]:
    from jaw_tasks.study.record import record_run  # noqa: PLC0415 - rclpy only with --record

    if run.task.posture or run.target_noise_m:
        raise TaskError('--record: a run at a grid posture or with target noise has no ROS graph counterpart '
                        '(the graph runs the built-in tasks)')
    bag_dir = out_dir / 'bags' / run.hash
    if bag_dir.exists():  # left by an interrupted attempt
        shutil.rmtree(bag_dir)
    options = {**run.task.options, 'bite_force_N': task.bite_force_N} if task.is_clench else dict(run.task.options)
    row = record_run(run.task.task, options, config, bag_dir, series)
    if row['graph_status'] != 0:
        raise TaskError(f'--record: the ROS graph failed: {row["graph_errors"]}')
    return row


def label_columns(run: RunSpec) -> dict[str, Any]:
    """The identifying columns of a run's row, and its overrides (lists as JSON text)."""
    row: dict[str, Any] = {'study': run.study, 'index': run.index, 'hash': run.hash, 'patient': run.patient,
                           'controller': run.controller, 'task': run.task.label, 'task_name': run.task.task,
                           'capacity_search': run.task.capacity}
    for key, value in run.overrides.items():
        row[key] = json.dumps(value) if isinstance(value, (list, dict)) else value
    return row


def metric_columns(series: TimeSeries, hold_from_s: float | None) -> dict[str, float]:
    """Paper-style metrics of one run as flat columns (mm, %, N)."""
    summary = summarize(series, hold_from_s=hold_from_s)
    row: dict[str, float] = {}
    for stat in ('mean_abs', 'max_abs'):
        for axis, key in zip(AXES, AXIS_KEYS):
            row[f'incisor_error_{stat}_{key}_mm'] = summary['incisor_error_mm'][stat][axis]
    for name, m in summary['muscles'].items():
        for phase in ('start', 'peak', 'end'):
            row[f'{name}_{phase}_pct'] = m[phase]['activation_pct']
            row[f'{name}_{phase}_N'] = m[phase]['force_N']
    end = series['activation'][-1]
    row['max_end_activation_pct'] = 100.0 * float(end.max())
    row['n_saturated_end'] = float(np.sum(end >= SATURATION))
    row['n_saturated_peak'] = float(np.sum(series['activation'].max(axis=0) >= SATURATION))
    bite = summary.get('bite_force_N', {})
    row['bite_force_target_N'] = bite.get('target', math.nan)
    row['bite_force_hold_mean_N'] = bite.get('hold_mean', math.nan)
    row['qp_non_optimal_steps'] = float(summary['qp']['non_optimal_steps'])
    row['qp_held_steps'] = float(summary['qp']['held_steps'])
    return row


def execute_run(run: RunSpec, out_dir: str, save_series: bool = True, record: bool = False) -> dict[str, Any]:
    """Run one study run and return its row (see :mod:`jaw_tasks.study.table` for the columns).

    Parameters
    ----------
    run : RunSpec
        The run.
    out_dir : str
        The study folder; the run's time series goes to ``series/<hash>.csv`` in it.
    save_series : bool
        Whether to write the time series (a capacity search writes the run at its capacity).
    record : bool
        Also run it through the ROS graph into ``bags/<hash>/bag`` (:mod:`jaw_tasks.study.record`);
        a run at a grid posture or with target noise has no graph counterpart and is refused.
    """
    start = time.perf_counter()
    row = label_columns(run)
    row.update(status='ok', error='', capacity_N=math.nan, capacity_limit_N=math.nan, capacity_trials=math.nan,
               capacity_limit_reason='', timeseries_path='')
    try:
        config = run.run_config()
        if run.task.capacity:
            at = None
            if run.task.posture:
                from jaw_tasks.study.postures import grid_posture  # noqa: PLC0415

                at = grid_posture(**run.task.posture)
            capacity = find_capacity(run.task.task, config, at=at)
            limit = [t.reason for t in capacity.trials if t.bite_force_N == capacity.limit_N]
            row.update(capacity_N=capacity.capacity_N, capacity_limit_N=capacity.limit_N,
                       capacity_trials=float(len(capacity.trials)), capacity_limit_reason=limit[0] if limit else '')
            task = _task(run, config, bite_force_N=capacity.capacity_N) if capacity.capacity_N > 0 else None
            # the held trial at the capacity is that run already (try_clench keeps a held trial's series)
            held = [t.series for t in capacity.trials if t.held and t.bite_force_N == capacity.capacity_N]
            series = held[0] if held else None
        else:
            task = with_target_noise(_task(run, config), run.target_noise_m, run.noise_seed)
            series = None
        if task is not None:
            series = run_task(task, config) if series is None else series
            row.update(metric_columns(series, task.force_ramp_s - 0.5 * config.h_s if task.is_clench else None))
            if save_series:
                path = Path(out_dir) / 'series' / f'{run.hash}.csv'
                path.parent.mkdir(parents=True, exist_ok=True)
                series.to_csv(path)
                row['timeseries_path'] = str(path.relative_to(out_dir))
            if record:
                row.update(_record(run, config, task, series, Path(out_dir)))
    except Exception as err:
        row.update(status='failed', error=f'{type(err).__name__}: {err}',
                   traceback=''.join(traceback.format_exception(err))[-2000:])
    row['wall_time_s'] = time.perf_counter() - start
    return row
