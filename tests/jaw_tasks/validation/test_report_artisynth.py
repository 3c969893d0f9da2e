"""jaw_tasks.validation.report_artisynth: findings and tables carry the measured numbers (short windows)."""
from __future__ import annotations

import numpy as np
import pytest

from jaw_tasks.validation.compare import distance_rms


@pytest.fixture(scope='module')
def measured():
    from jaw_tasks.validation.report_artisynth import measure_artisynth
    lines = []
    result = measure_artisynth(lines.append, hemi_duration_s=0.1, passive_duration_s=2.2, drive_duration_s=0.4,
                               with_capacities=False)
    return result, lines


def test_findings_are_numbers_with_their_meaning(measured):
    from jaw_tasks.validation.report_artisynth import findings
    m, progress = measured
    assert [line.split(':')[0] for line in progress[:5]] == [f'[ArtiSynth hemi] {t}' for t in
                                                             ('rest_to_open', 'open_to_close', 'clench_dev15',
                                                              'clench_dev10', 'clench_ip')]
    lines = findings(m)
    assert all(line[0].isdigit() or line.split(':')[0] in ('incisorForce', 'stiffness', 'capacities')
               for line in lines)
    assert any(line.startswith('5.3 pp at peak OPEN->CLOSE') and '61 ms in jaw_lab and 63 ms' in line for line in lines)
    be = next(p for p in m.passive if p.result.name == 'incisorForce (BackwardEuler step)')
    assert any(f'{distance_rms(be.result.traces[0]):.3f} mm BackwardEuler-compatible' in line for line in lines)
    assert any(line.startswith('10.9 N') and '0.0348 per N' in line for line in lines)
    assert any(line.startswith('2.16 mm') for line in lines)
    assert not any(line.startswith('capacities') for line in lines)  # not measured here


def test_tables_hold_every_task_and_run(measured):
    from jaw_tasks.validation.report_artisynth import artisynth_tables
    m, _ = measured
    tables = artisynth_tables(m)
    hemi = tables[0].markdown()
    for h in m.hemi:
        assert f'| {h.task} | {np.sqrt(np.mean(h.rms_pp ** 2)):.3f} |' in hemi
    passive = next(t for t in tables if t.title == 'Intact passive runs with forces').markdown()
    assert passive.count('| incisorForce (') == 2 and passive.count('| stiffness (') == 2
    joints = tables[-1].markdown()
    assert '| RTMJ |' in joints and '| RBITE |' not in joints  # no bolus force in the first 0.4 s
