"""`jaw-lab validate`: refuses a non-empty output folder; the report files hold the measured agreement."""
from __future__ import annotations

import pytest

from jaw_tasks.app.cli import main
from jaw_tasks.validation.compare import (
    distance_rms,
)
from jaw_tasks.validation.report import RERUN_FINDINGS
from jaw_tasks.validation.runs_inverse import inverse
from jaw_tasks.validation.runs_passive import incisor_force


def test_validate_refuses_a_non_empty_out(tmp_path, capsys):
    (tmp_path / 'keep.txt').write_text('x')
    assert main(['validate', '--out', str(tmp_path), '--no-explain']) == 2
    assert 'not empty' in capsys.readouterr().err and (tmp_path / 'keep.txt').read_text() == 'x'


def test_report_files_hold_the_measured_agreement(tmp_path):
    """Short windows of two real runs through the report writer; files read back independently."""
    import json
    from functools import partial

    from jaw_tasks.validation.report import write_validation_report
    lines = []
    todo = {'incisorForce': partial(incisor_force, duration_s=0.3), 'inverse': partial(inverse, duration_s=0.3)}
    result = write_validation_report(tmp_path / 'v', progress=lines.append, runs_to_do=todo, explain=False,
                                     artisynth=None)
    assert [line.split(':')[0] for line in lines] == ['[1/2] incisorForce', '[2/2] inverse']
    numbers = json.loads((tmp_path / 'v' / 'agreement.json').read_text())
    run = {r.name: r for r in result.runs}['incisorForce']
    d = numbers['incisorForce'][run.traces[0].name][-1]
    assert d['column'] == 'distance' and d['rms'] == pytest.approx(distance_rms(run.traces[0]))
    md = result.markdown.read_text()
    assert f'| incisorForce | {distance_rms(run.traces[0]):.2f} |' in md and '| rightchew |' in md
    finding = f'- incisorForce: incisor RMS distance {distance_rms(run.traces[0]):.2f} mm'  # first, in the findings
    assert finding in md.replace('- ⚠ ', '- ') and md.index('## Findings') < md.index('| incisorForce |')
    assert '![incisorForce 0](incisorForce_0.png)' in md and (tmp_path / 'v' / 'incisorForce_0.png').stat().st_size
    assert result.html.read_text().count('data:image/png;base64,') == 4  # incisorForce 1 + inverse 3 traces
    with pytest.raises(FileExistsError, match='not empty'):
        write_validation_report(tmp_path / 'v', runs_to_do=todo)


def test_report_opens_with_the_findings_against_artisynths_reruns(tmp_path):
    """Short windows of the reruns' comparisons: findings first, in the Markdown, the HTML and the JSON."""
    import json
    from functools import partial

    from jaw_tasks.validation.report import write_validation_report
    from jaw_tasks.validation.report_artisynth import measure_artisynth
    measure = partial(measure_artisynth, hemi_duration_s=0.1, passive_duration_s=0.5, drive_duration_s=0.2,
                      with_capacities=False)
    result = write_validation_report(tmp_path / 'v', progress=lambda line: None, explain=False,
                                     runs_to_do={'inverse': partial(inverse, duration_s=0.1)}, artisynth=measure)
    md = result.markdown.read_text().splitlines()
    first_section = next(line for line in md if line.startswith('## '))
    assert first_section == '## Findings'
    numbers = json.loads((tmp_path / 'v' / 'agreement.json').read_text())
    findings = [f['text'] for f in numbers['findings'][RERUN_FINDINGS]]
    assert findings and all(f'- {line}' in md for line in findings)
    assert 'hemi open_to_close' in numbers and 'stiffness (BackwardEuler step)' in numbers
    excitation = numbers['hemi open_to_close']['open_to_close: excitation']
    assert max(a['max_abs'] for a in excitation) == pytest.approx(100.0, abs=0.01)  # pp: RSP at the openers' release
    assert '<h2 id="findings">Findings</h2>' in result.html.read_text()
