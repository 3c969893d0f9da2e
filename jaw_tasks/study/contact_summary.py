"""The one-sided / activation-dynamics comparison of a study folder as one Markdown table.

``python -m jaw_tasks.study.contact_summary STUDY_DIR [--patients BILATERAL ONE_SIDED]`` reads a study run
from ``config/studies/one_sided_activation.yaml`` (``results.parquet`` and the saved series) and prints,
per task, the four matched plant/controller pairs: the paper's (bilateral plant, QP ``paper``), one-sided
(one-sided plant, QP ``one_sided``), and both with activation dynamics (``*_activation``). A cell is the
peak activation (%), the smallest RTMJ force (N, < 0: the joint pulls) and the largest incisor error (mm),
the peak excitation (%) after a slash when there are excitations; a capacity row gives the capacity (N).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from jaw_tasks.core.errors import TaskError

#: (column title, plant suffix, controller) of the compared pairs.
PAIRS = (('paper (bilateral)', '', 'paper'), ('one-sided', '_one_sided', 'one_sided'),
         ('paper + activation dynamics', '', 'paper_activation'),
         ('one-sided + activation dynamics', '_one_sided', 'one_sided_activation'))


def cell(row: pd.Series, study_dir: Path) -> str:
    """One run's cell (module docstring)."""
    if row['status'] != 'ok':
        return f'failed ({str(row["error"]).split(":")[0]})'
    if row['capacity_search']:
        return f'{row["capacity_N"]:.1f} N'
    series = pd.read_csv(study_dir / row['timeseries_path'])
    activation = series[[c for c in series.columns if c.startswith('activation.')]].to_numpy()
    excitation = series[[c for c in series.columns if c.startswith('excitation.')]].to_numpy()
    incisor = series[[f'incisor_m.{a}' for a in 'xyz']].to_numpy()
    target = series[[f'target_incisor_m.{a}' for a in 'xyz']].to_numpy()
    error_mm = 1e3 * np.linalg.norm(incisor - target, axis=1).max()
    peak = f'{100 * activation.max():.0f}' + (f'/{100 * excitation.max():.0f}' if excitation.size else '')
    return f'{peak} % · {series["constraint_force_N.RTMJ"].min():.2f} N · {error_mm:.2f} mm'


def contact_table(study_dir: Path, patient: str = 'hemi') -> str:
    """The Markdown table of ``patient`` (and ``<patient>_one_sided``) in ``study_dir``.

    Raises
    ------
    TaskError
        No ``results.parquet`` in ``study_dir``, or a pair of the table has no run of a task.
    """
    results_path = study_dir / 'results.parquet'
    if not results_path.exists():
        raise TaskError(f'{study_dir}: not a study folder (no results.parquet)')
    results = pd.read_parquet(results_path)
    tasks = list(dict.fromkeys(results['task']))
    lines = ['| task | ' + ' | '.join(title for title, _, _ in PAIRS) + ' |', '|---' * (len(PAIRS) + 1) + '|']
    for task in tasks:
        cells = []
        for _, suffix, controller in PAIRS:
            match = results[(results['patient'] == patient + suffix) & (results['controller'] == controller)
                            & (results['task'] == task)]
            if len(match) != 1:
                raise TaskError(f'{study_dir}: no run of {task!r} for patient {patient + suffix!r} and '
                                f'controller {controller!r} (found {len(match)})')
            cells.append(cell(match.iloc[0], study_dir))
        lines.append(f'| {task} | ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines)


def main(argv: list[str] | None = None) -> int:
    """Print the table; exit 2 if the folder is not such a study."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('study_dir', type=Path)
    parser.add_argument('--patient', default='hemi', help='the bilateral patient (its one-sided twin is '
                        '<patient>_one_sided); default hemi')
    args = parser.parse_args(argv)
    try:
        print(contact_table(args.study_dir, args.patient))
    except TaskError as err:
        print(f'contact_summary: {err}', file=sys.stderr)
        return 2
    return 0


if __name__ == '__main__':
    sys.exit(main())
