"""``jaw-lab study SPEC.yaml`` (run a virtual-patient study on Dask) and ``jaw-lab study-report DIR``.

The heavy modules (dask, pyarrow, matplotlib) are imported when a command runs.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from jaw_sim.config import load_yaml
from jaw_sim.errors import ConfigError
from jaw_tasks.app.commands_run import default_out_dir
from jaw_tasks.app.preflight import require_ros
from jaw_tasks.core.errors import InputError, TaskError
from jaw_tasks.core.output_paths import check_out_dir, check_writable_dir

#: Files of which a folder written by ``jaw-lab study`` has at least one (a study resumes only such a folder).
STUDY_FILES = ('study.yaml', 'results.parquet', 'fit.json')


def add_study(sub: argparse._SubParsersAction) -> None:
    """Register ``study``."""
    p = sub.add_parser('study', help='run a study file (cohort x tasks x controllers) on Dask into one Parquet table',
                       description='Expand a study file into runs and run those not yet in --out on a Dask cluster '
                       '(default: local worker processes on 127.0.0.1). Rerun the same command to resume. '
                       'Exit 1 if a run failed (its error is in the table), 2 if the file is invalid.')
    p.add_argument('spec', type=Path, help='study file (YAML; see docs/studies.md)')
    p.add_argument('--out', type=Path, help='study folder (default: out/study-<name>); an existing one is resumed')
    p.add_argument('--scheduler', metavar='ADDRESS', help='existing Dask scheduler, e.g. tcp://127.0.0.1:8786')
    p.add_argument('--workers', type=int, metavar='N', help='worker processes of the local cluster (default: CPUs)')
    p.add_argument('--record', action='store_true', help='also record every run through the ROS graph into '
                   'bags/<hash>/bag (one ROS domain per worker)')
    p.add_argument('--no-report', action='store_true', help='do not write the study report at the end')
    p.add_argument('--quiet', action='store_true', help='no progress bar')
    p.set_defaults(func=study_command)


def study_command(args: argparse.Namespace) -> int:
    """Execute ``jaw-lab study``."""
    from jaw_tasks.study.runner import run_study  # noqa: PLC0415 - dask only when needed
    from jaw_tasks.study.spec import load_study  # noqa: PLC0415

    if args.workers is not None and args.workers < 1:
        print(f'error: --workers: {args.workers} is out of range; allowed >= 1', file=sys.stderr)
        return 2
    try:
        if load_yaml(args.spec).get('kind') == 'fit':
            return fit_command(args)
        study = load_study(args.spec)
    except ConfigError as err:
        print(f'error: {err}', file=sys.stderr)
        return 2
    out = args.out or default_out_dir(f'study-{study.name}')
    check_study_out(out)
    if args.record:
        require_ros(alternative='no --record')
    try:
        result = run_study(study, out, scheduler=args.scheduler, workers=args.workers, source=args.spec,
                           show_progress=not args.quiet, record=args.record)
    except TaskError as err:
        print(f'error: {err}', file=sys.stderr)
        return 2
    print(f'{study.name}: {result.n_runs} runs ({result.n_skipped} already done, {result.n_ok} ok, '
          f'{result.n_failed} failed now) in {result.wall_time_s:.1f} s; table {result.table}')
    if not args.no_report:
        from jaw_tasks.study.report import write_study_report  # noqa: PLC0415 - matplotlib only when needed

        print(f'report: {write_study_report(out)}')
    return 1 if result.n_failed else 0


def check_study_out(out: Path) -> None:
    """Refuse ``out`` as a study folder before the study starts: a non-study folder, a place that cannot be written.

    Raises
    ------
    InputError
        ``out`` is a non-empty folder with none of :data:`STUDY_FILES`, or cannot be written.
    """
    if out.is_dir() and any(out.iterdir()):
        if not any((out / name).exists() for name in STUDY_FILES):
            raise InputError(f'--out {out}: not a study folder (none of {", ".join(STUDY_FILES)}); a study resumes '
                             'only its own folder; choose another --out')
        check_writable_dir(out, '--out')
    else:
        check_out_dir(out, 'study')


def fit_command(args: argparse.Namespace) -> int:
    """Execute ``jaw-lab study`` of a ``kind: fit`` study (calibration, :mod:`jaw_tasks.study.fit`)."""
    from jaw_tasks.study.fit import dask_map, load_fit_spec, run_fit_study  # noqa: PLC0415 - dask only when needed
    from jaw_tasks.study.fit_report import write_fit_report  # noqa: PLC0415
    from jaw_tasks.study.runner import dask_client  # noqa: PLC0415

    try:
        spec = load_fit_spec(args.spec)
    except (ConfigError, TaskError) as err:
        print(f'error: {err}', file=sys.stderr)
        return 2
    out = args.out or default_out_dir(f'study-{spec.name}')
    check_study_out(out)
    client, cluster = dask_client(args.scheduler, args.workers)
    try:
        run_fit_study(spec, out, dask_map(client))
    except TaskError as err:
        print(f'error: {err}', file=sys.stderr)
        return 1
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    print(f'report: {write_fit_report(out)}')
    return 0


def add_study_report(sub: argparse._SubParsersAction) -> None:
    """Register ``study-report``."""
    p = sub.add_parser('study-report', help='figures and tables of a study folder (heat maps, tornado charts)',
                       description='Write report.md (and PNG figures) of a study folder: a bite-force map as heat '
                       'maps with IP, DEV10 and DEV15 marked; a sensitivity study as tornado charts and a ranking.')
    p.add_argument('study_dir', type=Path, help='folder written by jaw-lab study')
    p.set_defaults(func=study_report_command)


def study_report_command(args: argparse.Namespace) -> int:
    """Execute ``jaw-lab study-report`` (also ``jaw-lab report`` of a study folder)."""
    from jaw_tasks.study.fit_report import write_fit_report  # noqa: PLC0415
    from jaw_tasks.study.report import write_study_report  # noqa: PLC0415 - matplotlib only when needed

    check_writable_dir(args.study_dir, 'STUDY_DIR')
    try:
        fit = (args.study_dir / 'fit.json').exists()
        print(f'report: {write_fit_report(args.study_dir) if fit else write_study_report(args.study_dir)}')
    except (TaskError, ConfigError) as err:
        print(f'error: {err}', file=sys.stderr)
        return 2
    return 0


def is_study_dir(path: Path) -> bool:
    """Whether ``path`` is a folder written by ``jaw-lab study``."""
    return path.is_dir() and (((path / 'results.parquet').exists() and (path / 'study.yaml').exists())
                              or (path / 'fit.json').exists())
