"""jaw_tasks.validation.reference_artisynth: the reruns' files read back against the csv and json modules."""
from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from jaw_tasks.validation.reference_artisynth import (
    HEMI_TASKS,
    HEMI_VARIANTS,
    hemi_capacity,
    hemi_timeseries,
    read_table,
    reference_artisynth_dir,
)


def test_every_hemi_table_matches_the_csv_module():
    for variant in HEMI_VARIANTS:
        for task in HEMI_TASKS:
            table = hemi_timeseries(variant, task)
            with (reference_artisynth_dir() / 'hemi_inverse' / variant / task / 'timeseries.csv').open() as f:
                rows = list(csv.DictReader(f))
            assert len(table['time_s']) == len(rows) == 500
            for name in ('time_s', 'act_RSP', 'RTMJ_N', 'inc_z_mm'):
                assert np.array_equal(table[name], [float(r[name]) for r in rows])
            assert table.stack(['act_RSP', 'act_RDI']).shape == (500, 2)


def test_capacities_match_the_json_module_and_their_trials():
    for task in ('clench_dev15', 'clench_dev10', 'clench_ip'):
        data = hemi_capacity('B_paperscar', task)
        raw = json.loads((reference_artisynth_dir() / 'hemi_inverse' / 'capacities' /
                          f'B_paperscar_{task}.json').read_text())
        assert data == raw
        held = [t['F'] for t in data['trials'] if t['held']]
        assert data['capacity_N'] == max(held) and data['limit_N'] > data['capacity_N']


def test_a_missing_column_names_the_file_and_the_column():
    table = read_table('intact_passive/stiffness/constraints.csv')
    with pytest.raises(KeyError, match=r"constraints\.csv: no column 'RTMJ_force_mN'"):
        table['RTMJ_force_mN']
    assert table.names_like('RTMJ_') == ['RTMJ_force_N', 'RTMJ_engaged', 'RTMJ_distance_m', 'RTMJ_fjaw_x_N',
                                         'RTMJ_fjaw_y_N', 'RTMJ_fjaw_z_N']


def test_the_readme_and_the_licence_travel_with_the_runs():
    root = reference_artisynth_dir()
    assert 'BSD-licensed' in (root / 'README.md').read_text()
    assert (root.parent / 'LICENSE').is_file() and (root.parent / 'NOTICE').is_file()
