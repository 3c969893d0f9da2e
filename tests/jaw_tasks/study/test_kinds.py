"""jaw_tasks.study.kinds: bite-force maps equal capacity searches; sensitivity effects are output ranges."""
from __future__ import annotations

import pytest
import yaml

from jaw_tasks.study.kinds import expand_study
from jaw_tasks.study.runner import run_study
from tests.support.study_cases import SHORT, _table


def test_bite_force_map_equals_find_capacity_at_the_same_postures(tmp_path):
    from jaw_tasks.core.capacity import find_capacity
    from jaw_tasks.study.postures import grid_posture

    spec = {'study': 'map', 'kind': 'bite_force_map', 'patients': [{'name': 'paper'}],
            'grid': {'opening_mm': [0.0, 6.0], 'deviation_mm': {'values': [15.0]}}, 'save_series': False}
    study = expand_study(spec)
    assert len(study.runs) == 2 and study.runs[1].run_config().model.bite_plane_offset_m > 1e-3
    (tmp_path / 'map.yaml').write_text(yaml.safe_dump(spec))
    out = tmp_path / 'out'
    table = _table(run_study(study, out, workers=2, show_progress=False, source=tmp_path / 'map.yaml').table.parent)
    assert (table['status'] == 'ok').all()
    for run in study.runs:
        direct = find_capacity('clench_ip', run.run_config(), at=grid_posture(**run.task.posture))
        row = table[table['hash'] == run.hash].iloc[0]
        assert row['capacity_N'] == direct.capacity_N and row['capacity_limit_N'] == direct.limit_N
        assert 50.0 < direct.capacity_N < direct.limit_N <= direct.capacity_N + 1.0  # a real limit, to 1 N
    # the row's metrics are those of the library run at the capacity (taken from the held trial, no rerun)
    from jaw_tasks.core.loop import run_task
    from jaw_tasks.core.tasks import clench
    from jaw_tasks.study.execute import metric_columns

    config = run.run_config()
    task = clench(grid_posture(**run.task.posture), config.model, bite_force_N=direct.capacity_N)
    expected = metric_columns(run_task(task, config), task.force_ramp_s - 0.5 * config.h_s)
    assert {k: row[k] for k in expected} == expected
    from jaw_tasks.study.report import write_study_report

    report = write_study_report(out).read_text()
    assert (out / 'bite_force_map.png').stat().st_size > 10_000
    for value in table['capacity_N']:
        assert f'{value:.1f}' in report  # the heat map's table
    best = table.loc[table['capacity_N'].idxmax()]  # the findings, first, name the largest capacity and where
    assert (f'capacity {best["capacity_N"]:.0f} N at opening {best["grid.opening_mm"]:.0f} mm, deviation '
            f'{best["grid.deviation_mm"]:.0f} mm') in report
    assert report.index('## Findings') < report.index('## Bite-force capacity map')


def test_sensitivity_effects_are_the_outputs_range_over_each_sweep(tmp_path):
    from jaw_tasks.study.report import sensitivity_effects, write_study_report

    spec = {'study': 'sens', 'kind': 'sensitivity', 'baseline': {'model': {'scar_stiffness_N_per_m': 200.0}},
            'parameters': {'model.scar_pre_stretch_m': {'values': [0.0, 0.02]},
                           'bounds.RSM': {'values': [[0.0, 0.2]]}},
            'tasks': [{'task': 'clench_ip', 'bite_force_N': 60.0, **SHORT}], 'save_series': False}
    (tmp_path / 'sens.yaml').write_text(yaml.safe_dump(spec))
    study = expand_study(spec)
    assert [r.patient for r in study.runs] == ['baseline', 'model.scar_pre_stretch_m=0.0',
                                              'model.scar_pre_stretch_m=0.02', 'bounds.RSM=[0.0, 0.2]']
    out = tmp_path / 'out'
    table = _table(run_study(study, out, workers=1, show_progress=False, source=tmp_path / 'sens.yaml').table.parent)
    effects = sensitivity_effects(table)
    rsm = effects[(effects['parameter'] == 'bounds.RSM') & (effects['output'] == 'RDI peak (%)')]
    assert len(rsm) == 1
    peaks = dict(zip(table['patient'], table['RDI_peak_pct']))
    expected = abs(peaks['bounds.RSM=[0.0, 0.2]'] - peaks['baseline'])
    assert rsm['range'].iloc[0] == pytest.approx(expected, abs=1e-12)
    stretch = effects[(effects['parameter'] == 'model.scar_pre_stretch_m') & (effects['output'] == 'RSP peak (%)')]
    values = [peaks_ for peaks_ in table[table['sensitivity.parameter'] != 'bounds.RSM']['RSP_peak_pct']]
    assert stretch['range'].iloc[0] == pytest.approx(max(values) - min(values), abs=1e-12)
    report = write_study_report(out).read_text()
    assert (out / 'tornado.png').stat().st_size > 10_000
    rdi = effects[effects['output'] == 'RDI peak (%)']
    top = rdi.loc[rdi['range'].idxmax()]
    assert f'{top["task"]}: RDI peak (%): {top["parameter"]} (range {top["range"]:.2f}' in report
