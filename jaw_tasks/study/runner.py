"""Running a study on Dask (``dask.distributed``), resumable, into one Parquet table.

Layout of a study folder::

    study.yaml         the study file as given (copied on the first run)
    parts/<hash>.parquet   one row per finished run, written atomically as it finishes
    results.parquet    every row of the current study, sorted by run index (rebuilt from parts/)
    series/<hash>.csv  the run's time series (if the study saves them)

Resume: a run whose ``parts/<hash>.parquet`` exists is not run again, whatever its status; so an
interrupted study (Ctrl-C, a killed process, a lost scheduler) continues with the same command.
By default the runs go to a :class:`~dask.distributed.LocalCluster` of single-threaded worker
processes on 127.0.0.1 (the scheduler's HTTP endpoint too, on a free loopback port); ``scheduler``
submits them to an existing cluster instead.
A worker that dies while running a run is replaced and the run retried; after
``allowed_failures`` deaths (Dask's ``distributed.scheduler.allowed-failures``, set for the local
cluster, the scheduler's own setting otherwise) the run is recorded as failed.
"""
from __future__ import annotations

import os
import shutil
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from jaw_tasks.core.errors import TaskError
from jaw_tasks.study.execute import execute_run, label_columns
from jaw_tasks.study.spec import RunSpec, Study

RESULTS = 'results.parquet'
PARTS = 'parts'
#: Worker deaths a run survives on the local cluster before it is recorded as failed.
ALLOWED_FAILURES = 2
#: Seconds between rebuilds of ``results.parquet`` while a study runs.
CONSOLIDATE_EVERY_S = 10.0


@dataclass(frozen=True)
class StudyResult:
    """Outcome of :func:`run_study`: counts and the table's path."""

    table: Path
    n_runs: int
    n_skipped: int
    n_ok: int
    n_failed: int
    wall_time_s: float


def write_part(out_dir: Path, row: dict[str, Any]) -> Path:
    """Write one row as ``parts/<hash>.parquet`` atomically (temporary file, then rename)."""
    parts = out_dir / PARTS
    parts.mkdir(parents=True, exist_ok=True)
    path = parts / f'{row["hash"]}.parquet'
    tmp = parts / f'.{row["hash"]}.{os.getpid()}.tmp'
    pq.write_table(pa.Table.from_pylist([row]), tmp)
    os.replace(tmp, path)
    return path


def finished_hashes(out_dir: Path) -> set[str]:
    """Hashes of the runs that have a part in ``out_dir``."""
    return {p.stem for p in (out_dir / PARTS).glob('*.parquet')}


def consolidate(out_dir: Path, study: Study) -> Path:
    """Rebuild ``results.parquet`` from the parts of the current study's runs, sorted by run index."""
    order = {r.hash: r.index for r in study.runs}
    frames = [pd.read_parquet(p) for p in sorted((out_dir / PARTS).glob('*.parquet')) if p.stem in order]
    table = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
    if not table.empty:
        table = table.sort_values('index', kind='stable').reset_index(drop=True)
    tmp = out_dir / f'.{RESULTS}.tmp'
    table.to_parquet(tmp, index=False)
    os.replace(tmp, out_dir / RESULTS)
    return out_dir / RESULTS


def _failed_row(run: RunSpec, message: str) -> dict[str, Any]:
    return {**label_columns(run), 'status': 'failed', 'error': message, 'wall_time_s': float('nan')}


def dask_client(scheduler: str | None, workers: int | None) -> tuple[Any, Any]:
    """A Dask client and its local cluster (``None`` when ``scheduler`` names a running one).

    Without ``scheduler``: a LocalCluster of ``workers`` processes (default: one per CPU) on 127.0.0.1,
    no dashboard.
    """
    import dask  # noqa: PLC0415 - only when a study runs
    from dask.distributed import Client, LocalCluster  # noqa: PLC0415

    if scheduler:
        return Client(scheduler, timeout='30s'), None
    dask.config.set({'distributed.scheduler.allowed-failures': ALLOWED_FAILURES})
    cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
                           host='127.0.0.1', dashboard_address='127.0.0.1:0', worker_dashboard_address=None,
                           silence_logs=40)
    return Client(cluster), cluster


def run_study(study: Study, out_dir: Path, *, scheduler: str | None = None, workers: int | None = None,
              source: Path | None = None, show_progress: bool = True, record: bool = False,
              on_row: Callable[[dict[str, Any]], None] | None = None) -> StudyResult:
    """Run every run of ``study`` not yet in ``out_dir`` on Dask and write the table.

    Parameters
    ----------
    study : Study
        The expanded study (:func:`jaw_tasks.study.spec.load_study`).
    out_dir : Path
        Study folder (created; an existing one is resumed).
    scheduler : str, optional
        Address of a running Dask scheduler, e.g. ``'tcp://127.0.0.1:8786'``; default: a local cluster.
    workers : int, optional
        Worker processes of the local cluster (default: one per CPU).
    source : Path, optional
        The study file, copied to ``out_dir/study.yaml`` the first time.
    show_progress : bool
        Show a progress bar (done, failed, ETA) on stderr.
    record : bool
        Also record every run through the ROS graph (:mod:`jaw_tasks.study.record`).
    on_row : callable, optional
        Called with every row as it is written.

    Raises
    ------
    TaskError
        ``out_dir`` holds a different study.
    """
    from dask.distributed import as_completed  # noqa: PLC0415
    from tqdm import tqdm  # noqa: PLC0415

    started = time.perf_counter()
    out_dir.mkdir(parents=True, exist_ok=True)
    if source is not None:
        copy = out_dir / 'study.yaml'
        if not copy.exists():
            shutil.copyfile(source, copy)
    done = finished_hashes(out_dir)
    todo = [r for r in study.runs if r.hash not in done]
    foreign = done - {r.hash for r in study.runs}
    if foreign and len(foreign) == len(done) and done:
        raise TaskError(f'{out_dir}: holds {len(done)} runs of another study (none of this one); use a new --out')
    counts = {'ok': 0, 'failed': 0}
    if todo:
        client, cluster = dask_client(scheduler, workers)
        save = bool(study.settings.get('save_series', True))
        bar = tqdm(total=len(todo), unit='run', disable=not show_progress, file=sys.stderr, dynamic_ncols=True)
        try:
            by_key, futures = {}, []
            for run in todo:
                future = client.submit(execute_run, run, str(out_dir.resolve()), save, record, key=f'run-{run.hash}',
                                       pure=False)
                by_key[future.key] = run
                futures.append(future)
            last = time.monotonic()
            for future in as_completed(futures):
                run = by_key[future.key]
                try:
                    row = future.result()
                except Exception as err:
                    row = _failed_row(run, f'{type(err).__name__}: {err}')
                write_part(out_dir, row)
                counts['ok' if row['status'] == 'ok' else 'failed'] += 1
                if on_row is not None:
                    on_row(row)
                bar.update(1)
                bar.set_postfix(done=counts['ok'], failed=counts['failed'])
                if time.monotonic() - last > CONSOLIDATE_EVERY_S:
                    consolidate(out_dir, study)
                    last = time.monotonic()
        finally:
            bar.close()
            client.close()
            if cluster is not None:
                cluster.close()
    table = consolidate(out_dir, study)
    return StudyResult(table, len(study.runs), len(study.runs) - len(todo), counts['ok'], counts['failed'],
                       time.perf_counter() - started)

