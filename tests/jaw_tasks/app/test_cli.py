"""Issue 17, parts 1, 3 and 5: one error path, outputs never overwritten nor half-written silently, missed goals.

Every case runs the real ``jaw-lab`` entry point (:func:`jaw_tasks.app.cli.main`) and checks the
exit code (2 bad input, 1 run failure, 130 interrupted), that stderr is one line naming the
problem (file, field, value) without a traceback, and what is left on disk.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from jaw_tasks.app.cli import main
from jaw_tasks.bag.status import bag_mark, incomplete_reason, mark_bag
from jaw_tasks.core.goals import GoalBounds, missed_goals
from jaw_tasks.core.outputs import (
    INCOMPLETE,
    write_status,
)
from jaw_tasks.core.tasks import make_task
from tests.support.report_cases import record_library_run


def _jaw_lab(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def _one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and 'Traceback' not in err, err
    return lines[0]


@pytest.fixture(scope='module')
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A short clench recorded in the graph's layout (library run)."""
    task = make_task('clench_ip', duration_s=0.05, force_ramp_s=0.02)
    return record_library_run(task, tmp_path_factory.mktemp('bags') / 'clench_ip').bag


def test_nan_time_step_names_the_field_not_an_infinite_range(capsys, tmp_path: Path) -> None:
    code, _, err = _jaw_lab(capsys, 'run', 'rest_to_open', '--no-ros', '--h-s', 'nan', '--out', str(tmp_path / 'a'))
    line = _one_line(err)
    assert code == 2 and 'h_s' in line and 'nan is not a finite number' in line and '(-inf, inf)' not in line
    assert not (tmp_path / 'a').exists()


@pytest.mark.parametrize('ros', [False, True])
def test_duration_shorter_than_one_step_is_refused_before_running(capsys, tmp_path: Path, ros: bool) -> None:
    argv = ['run', 'rest_to_open', '--duration-s', '0.0001', '--out', str(tmp_path / 'short')]
    code, _, err = _jaw_lab(capsys, *argv, *([] if ros else ['--no-ros']))
    line = _one_line(err)
    assert code == 2 and 'duration_s: 0.0001 s is shorter than one step (h_s = 0.001 s)' in line
    assert not (tmp_path / 'short').exists()  # no empty bag either


def test_out_on_a_file_or_below_one_or_unwritable(capsys, tmp_path: Path) -> None:
    a_file = tmp_path / 'a_file'
    a_file.write_text('keep me')
    for out, why in ((a_file, 'exists and is not a folder'), (a_file / 'sub', f'{a_file} is not a folder'),
                     (Path('/proc/jaw_lab_out'), 'cannot write in /proc')):
        code, _, err = _jaw_lab(capsys, 'run', 'clench_ip', '--no-ros', '--out', str(out))
        line = _one_line(err)
        assert code == 2 and str(out) in line and why in line, line
    assert a_file.read_text() == 'keep me'


def test_debug_prints_the_traceback(capsys, tmp_path: Path) -> None:
    code, _, err = _jaw_lab(capsys, '--debug', 'run', 'rest_to_open', '--no-ros', '--h-s', 'nan')
    assert code == 2 and 'Traceback' in err and err.strip().endswith('nan is not a finite number')


def test_report_of_a_missing_bag_is_refused_in_one_line(capsys, tmp_path: Path) -> None:
    code, _, err = _jaw_lab(capsys, 'report', str(tmp_path / 'nope'), '--out', str(tmp_path / 'r'))
    assert code == 2 and _one_line(err) == f'jaw-lab report: {tmp_path / "nope"}: no such bag folder or file'
    assert not (tmp_path / 'r').exists()  # no empty "0 of 1 bags" report


@pytest.mark.slow
def test_report_refuses_an_earlier_report_unless_overwrite(capsys, tmp_path: Path, bag: Path) -> None:
    out = tmp_path / 'report'
    assert _jaw_lab(capsys, 'report', str(bag), '--out', str(out))[0] == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    code, _, err = _jaw_lab(capsys, 'report', str(bag), '--out', str(out))
    line = _one_line(err)
    assert code == 2 and str(out) in line and 'not empty' in line and '--overwrite' in line
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before  # report.md and summary.json kept
    (out / 'stale.png').write_bytes(b'old figure')
    assert _jaw_lab(capsys, 'report', str(bag), '--out', str(out), '--overwrite')[0] == 0
    assert not (out / 'stale.png').exists() and (out / 'report.md').stat().st_size > 0
    assert not [p for p in out.iterdir() if p.name.endswith('.tmp')]


def test_overwrite_replaces_only_an_earlier_output_of_the_same_command(capsys, tmp_path: Path, bag: Path) -> None:
    other = tmp_path / 'thesis'
    other.mkdir()
    (other / 'chapter1.tex').write_text('precious')
    code, _, err = _jaw_lab(capsys, 'report', str(bag), '--out', str(other), '--overwrite')
    assert code == 2 and '--overwrite replaces only an earlier `jaw-lab report` output' in _one_line(err)
    assert [p.name for p in other.iterdir()] == ['chapter1.tex'] and (other / 'chapter1.tex').read_text() == 'precious'


def test_run_marks_its_folder_complete_or_incomplete(capsys, tmp_path: Path) -> None:
    out = tmp_path / 'run'
    code, _, _ = _jaw_lab(capsys, 'run', 'rest_to_open', '--no-ros', '--duration-s', '0.02', '--out', str(out))
    assert code == 0
    data = json.loads((out / 'summary.json').read_text())
    assert data['status'] == 'complete' and data['summary']['n_steps'] == 20
    assert (out / 'timeseries.csv').read_text().count('\n') == 21


@pytest.mark.slow
def test_an_incomplete_run_is_shown_in_the_report(capsys, tmp_path: Path, bag: Path) -> None:
    """A bag marked incomplete, a bag never closed and a run folder whose summary says so are all flagged."""
    assert incomplete_reason(bag) == ''
    mark_bag(bag, INCOMPLETE, 'interrupted at step 30')
    try:
        assert bag_mark(bag) == ('incomplete', 'interrupted at step 30')
        out = tmp_path / 'report'
        code, stdout, _ = _jaw_lab(capsys, 'report', str(bag), '--out', str(out))
        assert code == 0 and 'incomplete runs: clench_ip' in stdout
        for page in ('report.md', 'report.html'):
            assert 'INCOMPLETE: interrupted at step 30' in (out / page).read_text()
        assert json.loads((out / 'summary.json').read_text())['runs']['clench_ip']['incomplete']
    finally:
        mark_bag(bag, 'complete')
    run_dir = tmp_path / 'killed_run'
    (run_dir / 'bag').mkdir(parents=True)
    write_status(run_dir, INCOMPLETE, 'the run started and has not finished')
    (run_dir / 'bag' / 'metadata.yaml').write_text((bag / 'metadata.yaml').read_text())
    assert incomplete_reason(run_dir / 'bag') == 'the run started and has not finished'
    os.remove(run_dir / 'bag' / 'metadata.yaml')
    assert 'did not close the bag' in incomplete_reason(run_dir / 'bag')


def test_a_force_target_beyond_the_posture_is_a_warning_with_the_achieved_force(capsys, tmp_path: Path) -> None:
    """999 N at DEV15 (capacity ~194 N): every QP step is optimal, but the hold misses by ~800 N."""
    out = tmp_path / 'big'
    code, stdout, err = _jaw_lab(capsys, 'run', 'clench_dev15', '--no-ros', '--bite-force-N', '999',
                                 '--duration-s', '0.25', '--out', str(out))
    data = json.loads((out / 'summary.json').read_text())
    bite = data['summary']['bite_force_N']
    assert code == 0 and data['summary']['qp']['non_optimal_steps'] == 0
    assert bite['hold_mean'] < 250 and bite['hold_max_abs_error'] > 700  # the physics: far below the target
    [warning] = data['warnings']
    assert warning.startswith(f'bite force target 999.0 N not reached in the hold: achieved mean '
                              f'{bite["hold_mean"]:.1f} N, off by up to {bite["hold_max_abs_error"]:.1f} N')
    assert 'capacity is unknown' in warning
    assert f'WARNING: {warning}' in stdout and f'jaw-lab run: warning: clench_dev15: {warning}' in err
    assert missed_goals(data['summary'], capacity_N=194.2)[0].endswith('the posture holds at most 194.2 N '
                                                                        '(capacity search)')


def test_goals_met_give_no_warning_and_a_tighter_bound_names_the_axis(capsys, tmp_path: Path) -> None:
    out = tmp_path / 'paper'
    assert _jaw_lab(capsys, 'run', 'clench_dev15', '--no-ros', '--duration-s', '0.25', '--out', str(out))[0] == 0
    assert json.loads((out / 'summary.json').read_text())['warnings'] == []
    summary = {'incisor_error_mm': {'max_abs': {'x (left)': 0.2, 'y (posterior)': 1.7, 'z (superior)': 0.9}}}
    assert missed_goals(summary) == ['incisor error up to 1.70 mm on y (posterior) (bound 1 mm)']
    assert missed_goals(summary, bounds=GoalBounds(max_incisor_error_m=2e-3)) == []


def test_replay_options_are_bad_input(capsys, tmp_path: Path, bag: Path) -> None:
    for option, value, text in (('--rate', 'nan', '--rate: must be a positive number, got nan'),
                                ('--delay-s', '-1', '--delay-s: must be a number >= 0, got -1.0')):
        code, _, err = _jaw_lab(capsys, 'replay', str(bag), option, value)
        assert code == 2 and _one_line(err) == f'jaw-lab replay: {text}'


@pytest.mark.slow
def test_the_report_shows_a_missed_force_target(capsys, tmp_path: Path) -> None:
    task = make_task('clench_ip', bite_force_N=900.0, duration_s=0.05, force_ramp_s=0.02)
    big = record_library_run(task, tmp_path / 'clench_ip_900').bag
    assert _jaw_lab(capsys, 'report', str(big), '--out', str(tmp_path / 'r'))[0] == 0
    run = json.loads((tmp_path / 'r' / 'summary.json').read_text())['runs']['clench_ip_900']
    [warning] = run['warnings']
    assert warning.startswith(f'bite force target 900.0 N not reached in the hold: achieved mean '
                              f'{run["bite_force_N"]["hold_mean"]:.1f} N')
    for page in ('report.md', 'report.html'):
        assert f'WARNING: {warning}' in (tmp_path / 'r' / page).read_text().replace('&#x27;', "'")
