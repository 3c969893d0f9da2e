"""``jaw-lab compare``: two real (shortened) ``jaw-lab experiments`` folders side by side, numbers read back.

The experiments' own report (``report/summary.json``), their ``summary.json`` and the bags read with
an independent MCAP reader (mcap_ros2) are the references; the paper's Table 2 is read with PyYAML.
"""
from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from jaw_tasks.analysis.compare import CLENCHES, RUNS
from jaw_tasks.app.cli import main
from jaw_tasks.app.commands_run import load_run_config
from jaw_tasks.app.paper_experiments import run_experiments
from jaw_tasks.core.observations import PAPER_TABLE2

CALIBRATED = Path(__file__).resolve().parents[3] / 'config' / 'patients' / 'paper_calibrated.yaml'


@pytest.fixture(scope='module')
def two_runs(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """The paper's experiments, 50 ms each, for the uncalibrated model and the calibrated patient."""
    root = tmp_path_factory.mktemp('experiments')
    for name, config in (('uncal', None), ('cal', load_run_config(CALIBRATED))):
        result = run_experiments(root / name, progress=lambda _: None, config=config, duration_s=0.05)
        assert result.ok, result.failures
    return root / 'uncal', root / 'cal'


def _json(path: Path) -> dict:
    return json.loads(path.read_text(encoding='utf-8'))


def _markdown_table(text: str, title_start: str) -> list[list[str]]:
    """The body rows of the Markdown table whose title starts with ``title_start``."""
    block = text.split(f'### {title_start}', 1)[1].split('\n### ', 1)[0]
    rows = [line for line in block.splitlines() if line.startswith('| ')][1:]
    return [[cell.strip() for cell in row.strip('|').split('|')] for row in rows]


def _rtmj_N(bag: Path) -> np.ndarray:
    (mcap,) = bag.glob('*.mcap')
    with mcap.open('rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        return np.array([msg.effort[list(msg.name).index('RTMJ')] for _, _, _, msg in
                         reader.iter_decoded_messages(topics=['/jaw/constraint_forces'])])


@pytest.mark.slow
def test_comparison_of_two_real_runs_carries_their_numbers(two_runs: tuple[Path, Path], tmp_path: Path) -> None:
    a_dir, b_dir = two_runs
    out = tmp_path / 'compare'
    assert main(['compare', str(a_dir), str(b_dir), '--out', str(out), '--labels', 'uncal', 'cal']) == 0
    numbers = _json(out / 'summary.json')
    assert numbers['status'] == 'complete' and numbers['problems'] == []
    text = (out / 'compare.md').read_text(encoding='utf-8')
    paper = yaml.safe_load(PAPER_TABLE2.read_text(encoding='utf-8'))['activation_pct']
    for label, folder in (('uncal', a_dir), ('cal', b_dir)):
        report = _json(folder / 'report' / 'summary.json')['runs']
        mine = numbers[label]
        capacities = _json(folder / 'summary.json')['capacities']
        assert mine['capacities_N'] == {k: v['capacity_N'] for k, v in capacities.items()}
        for run in RUNS:  # every run's summary is the experiments' report's
            assert mine['runs'][run]['summary']['muscles'] == report[run]['muscles'], run
            assert mine['runs'][run]['summary']['incisor_error_mm'] == report[run]['incisor_error_mm'], run
            rtmj = _rtmj_N(folder / run / 'bag')
            assert mine['runs'][run]['joint_force_N'] == {'max': rtmj.max(), 'end': rtmj[-1]}, run
        r2o, o2c = report['rest_to_open']['muscles'], report['open_to_close']['muscles']
        rms = []
        for muscle, observed in paper.items():  # Table 2: first step, peak, last step of the two movements
            expected = [r2o[muscle]['start']['activation_pct'], r2o[muscle]['peak']['activation_pct'],
                        r2o[muscle]['end']['activation_pct'], o2c[muscle]['peak']['activation_pct'],
                        o2c[muscle]['end']['activation_pct']]
            assert mine['hinge_activation_pct'][muscle] == pytest.approx(expected, rel=1e-12, abs=1e-12)
            rms.append(np.subtract(expected, observed))
        per_column = np.sqrt(np.mean(np.square(rms), axis=0))
        assert [mine['hinge_fit'][c]['rms_pp'] for c in mine['hinge_fit'] if c != 'objective_pp'] == \
            pytest.approx(per_column.tolist(), rel=1e-9)
        assert mine['hinge_fit']['objective_pp'] == pytest.approx(np.sqrt(np.mean(per_column ** 2)), rel=1e-9)
    # The Markdown shows both and B - A, rounded as printed.
    capacity = _markdown_table(text, 'Bite-force capacity')
    for (posture, task), row in zip(CLENCHES, capacity):
        a, b = (numbers[k]['capacities_N'][task] for k in ('uncal', 'cal'))
        assert row[:4] == [posture, f'{a:.1f}', f'{b:.1f}', f'{b - a:+.1f}']
    fit = _markdown_table(text, 'Table 2: fit to the paper')[-1]
    assert fit[1:3] == [f'{numbers[k]["hinge_fit"]["objective_pp"]:.1f}' for k in ('uncal', 'cal')]
    ip = _markdown_table(text, 'Clench at IP')
    rmp = next(r for r in ip if r[0] == 'RMP')
    ends = [numbers[k]['runs']['clench_ip_paper']['summary']['muscles']['RMP']['end']['activation_pct']
            for k in ('uncal', 'cal')]
    assert rmp == ['RMP', f'{ends[0]:.1f}', f'{ends[1]:.1f}', f'{ends[1] - ends[0]:+.1f}']
    joint = _markdown_table(text, 'Joint force')
    assert joint[0][0] == 'rest_to_open max' and float(joint[0][1]) == pytest.approx(
        numbers['uncal']['runs']['rest_to_open']['joint_force_N']['max'], abs=0.05)
    findings = numbers['findings']  # first on the page: the fits and capacities, as computed above
    assert [f['values']['objective_pp'] for f in findings['Movements against the paper']] == [
        numbers[k]['hinge_fit']['objective_pp'] for k in ('uncal', 'cal')]
    assert [(f['values']['a_N'], f['values']['b_N']) for f in findings['Bite-force capacity per posture']] == [
        tuple(numbers[k]['capacities_N'][task] for k in ('uncal', 'cal')) for _, task in CLENCHES]
    assert text.index('## Findings') < text.index('## Tables')
    html = (out / 'compare.html').read_text(encoding='utf-8')
    assert 'data:image/png;base64,' in html and 'Bite-force capacity by posture' in html
    assert (out / 'hinge_columns.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


@pytest.mark.slow
def test_a_missing_run_is_shown_and_reported(two_runs: tuple[Path, Path], tmp_path: Path) -> None:
    a_dir, b_dir = two_runs
    partial = tmp_path / 'partial'
    shutil.copytree(b_dir, partial)
    record = _json(partial / 'summary.json')
    del record['bags']['clench_ip_paper']
    (partial / 'summary.json').write_text(json.dumps(record))
    shutil.rmtree(partial / 'rest_to_open' / 'bag')  # a moved bag that is gone
    record['bags']['rest_to_open'] = str(partial / 'rest_to_open' / 'bag')
    (partial / 'summary.json').write_text(json.dumps(record))
    out = tmp_path / 'compare'
    assert main(['compare', str(a_dir), str(partial), '--out', str(out)]) == 1
    text = (out / 'compare.md').read_text(encoding='utf-8')
    assert '- ✖ partial: no clench_ip_paper run' in text
    assert re.search(r'- ✖ partial: rest_to_open: .*rest_to_open/bag', text)
    assert '- ✖ partial: no REST→OPEN and OPEN→CLOSE runs, no fit to Table 2' in text
    rmp = next(r for r in _markdown_table(text, 'Clench at IP') if r[0] == 'RMP')
    assert rmp[2:] == ['–', '–'] and rmp[1] != '–'
    fit = _markdown_table(text, 'Table 2: fit to the paper')[-1]
    assert fit[2] == '–' and fit[1] != '–'  # no REST->OPEN: no hinge columns for B


def test_bad_inputs_are_refused_with_the_file_named(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / 'a').mkdir()
    (tmp_path / 'b').mkdir()
    (tmp_path / 'b' / 'summary.json').write_text('{"status": "complete"}')
    assert main(['compare', str(tmp_path / 'a'), str(tmp_path / 'b'), '--out', str(tmp_path / 'o')]) == 2
    assert f'{tmp_path / "a"}: not a jaw-lab experiments folder (summary.json' in capsys.readouterr().err
    (tmp_path / 'a' / 'summary.json').write_text('{"status": "complete", "bags": {}}')
    assert main(['compare', str(tmp_path / 'a'), str(tmp_path / 'b'), '--out', str(tmp_path / 'o')]) == 2
    assert 'b/summary.json: not the summary of jaw-lab experiments (no "bags")' in capsys.readouterr().err
    assert main(['compare', str(tmp_path / 'a'), str(tmp_path / 'a'), '--labels', 'x', 'x']) == 2
    assert '--labels must be two different names' in capsys.readouterr().err
    assert not (tmp_path / 'o').exists()  # nothing written
