"""The comparison's tables from known numbers: B - A, the paper's Table 2 differences, '–' where a run is missing."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from jaw_tasks.analysis.compare import (
    RUNS,
    Experiments,
    RunData,
    capacity_table,
    clench_tables,
    hinge_tables,
    joint_table,
    tracking_table,
)
from jaw_tasks.core.observations import COLUMNS, HingeColumns, load_hinge_observations
from jaw_tasks.core.summary import AXES

OBSERVED = load_hinge_observations()


def run_data(scale: float) -> RunData:
    muscles = {m: {p: {'activation_pct': scale * (k + 1), 'force_N': 0.0} for p in ('start', 'peak', 'end')}
               for k, m in enumerate(('RAT', 'RMP'))}
    summary = {'muscles': muscles, 'incisor_error_mm': {'mean_abs': {a: scale * 1e-3 for a in AXES}},
               'bite_force_N': {'hold_mean': 100.0 * scale}}
    return RunData(summary, {'max': 40.0 * scale, 'end': 30.0 * scale})


def experiments(label: str, scale: float, hinge_offset_pp: float | None, runs: tuple[str, ...] = RUNS) -> Experiments:
    hinge = None if hinge_offset_pp is None else HingeColumns(
        OBSERVED.names, np.clip(OBSERVED.activation + hinge_offset_pp / 100, 0, 1))
    return Experiments(label, Path(label), 'complete', {'clench_dev15': 190.0 * scale, 'clench_ip': 260.0 * scale},
                       {r: run_data(scale) for r in runs}, hinge)


def test_every_table_shows_a_b_and_b_minus_a() -> None:
    a, b = experiments('A', 1.0, 0.0), experiments('B', 1.5, 2.0)
    capacity = capacity_table(a, b).rows
    assert capacity[0] == ('DEV15', '190.0', '285.0', '+95.0', '124.0')
    assert capacity[1] == ('DEV10', '–', '–', '–', '111.0')  # no capacity for DEV10 in either
    dev15 = clench_tables(a, b)[0]
    assert dev15.rows[1] == ('RMP', '2.0', '3.0', '+1.0') and dev15.rows[-1][1:] == ('100.0', '150.0', '+50.0')
    assert tracking_table(a, b).rows[0] == ('rest_to_open x', '0.0010', '0.0015', '+0.0005')
    assert joint_table(a, b).rows[:2] == (('rest_to_open max', '40.0', '60.0', '+20.0'),
                                          ('rest_to_open end', '30.0', '45.0', '+15.0'))


def test_table_2_is_shown_against_the_paper() -> None:
    a, b = experiments('A', 1.0, 0.0), experiments('B', 1.0, 2.0)
    *columns, fit = hinge_tables(a, b)
    assert len(columns) == len(COLUMNS)
    i, j = OBSERVED.names.index('RDI'), COLUMNS.index('OPEN')
    paper = 100 * OBSERVED.activation[i, j]
    row = next(r for r in columns[j].rows if r[0] == 'RDI')
    assert row == ('RDI', f'{paper:.1f}', f'{paper:.1f}', f'{paper + 2:.1f}', '+0.0', '+2.0')
    # A is the paper: RMS 0, cosine 1; B is 2 pp above on every muscle (none is clipped at 100 %).
    assert fit.rows[j][1:4] == ('0.0', '2.0', '+2.0') and fit.rows[j][4] == '1.00'
    assert fit.rows[-1][1:4] == ('0.0', '2.0', '+2.0')


def test_missing_runs_and_columns_show_as_dashes() -> None:
    a = experiments('A', 1.0, 0.0)
    b = experiments('B', 1.0, None, runs=('rest_to_open',))
    assert clench_tables(a, b)[2].rows[0] == ('RAT', '1.0', '–', '–')
    assert next(r for r in hinge_tables(a, b)[0].rows if r[0] == 'RPT')[3] == '–'
    assert hinge_tables(a, b)[-1].rows[-1][1:4] == ('0.0', '–', '–')
    assert joint_table(a, b).rows[2] == ('open_to_close max', '40.0', '–', '–')


@pytest.mark.parametrize('offset', [-200.0])
def test_clipped_predictions_stay_in_range(offset: float) -> None:
    """A prediction of 0 % everywhere: RMS equals the paper's own RMS per column."""
    a, b = experiments('A', 1.0, 0.0), experiments('B', 1.0, offset)
    fit = hinge_tables(a, b)[-1]
    for j, _ in enumerate(COLUMNS):
        assert fit.rows[j][2] == f'{np.sqrt(np.mean((100 * OBSERVED.activation[:, j]) ** 2)):.1f}'
