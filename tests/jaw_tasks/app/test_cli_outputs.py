"""Issue 25, items 1, 2, 8, 9, 10 and 13: no sub-command destroys data, bad input is refused (exit 2) first.

Every case runs the real ``jaw-lab`` entry point (:func:`jaw_tasks.app.cli.main`) on the real file
system and checks the exit code, the one line on stderr and, byte for byte, what is left on disk.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
import yaml

from jaw_tasks.app.cli import main
from jaw_tasks.bag.status import incomplete_reason
from jaw_tasks.core.output_paths import MARKER_FILE, output_folder
from jaw_tasks.core.outputs import COMPLETE, INCOMPLETE, STARTED_REASON, read_status, write_status
from jaw_tasks.core.tasks import make_task
from jaw_tasks.io.formats import read_tracking
from tests.support.paths import checkout_env
from tests.support.report_cases import record_library_run
from tests.support.study_cases import tiny_spec


def _jaw_lab(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str]:
    """The exit code and the one line ``jaw-lab`` printed on stderr (no traceback)."""
    code = main(list(argv))
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert 'Traceback' not in err, err
    return code, lines[-1] if lines else ''


def _contents(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob('*')) if p.is_file()}


@pytest.fixture(scope='module')
def run_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A run folder as ``jaw-lab run`` leaves it: its marker, summary.json, timeseries.csv and the bag."""
    out = tmp_path_factory.mktemp('runs') / 'run'
    with output_folder(out, 'run') as folder:
        record_library_run(make_task('clench_ip', duration_s=0.05, force_ramp_s=0.02), folder.path / 'bag')
        (folder.path / 'summary.json').write_text('{"status": "complete"}')
        (folder.path / 'timeseries.csv').write_text('t_s\n0.0\n')
        folder.commit()
    return out


def test_report_overwrite_of_the_run_folder_it_reads_deletes_nothing(capsys, run_folder: Path) -> None:
    before = _contents(run_folder)
    code, line = _jaw_lab(capsys, 'report', str(run_folder / 'bag'), '--out', str(run_folder), '--overwrite')
    assert code == 2 and line == (f'jaw-lab report: --out {run_folder}: holds the input {run_folder / "bag"} of this '
                                  'command; choose another --out')
    assert _contents(run_folder) == before


@pytest.mark.slow
def test_a_failing_report_leaves_the_earlier_report_intact(capsys, tmp_path: Path, run_folder: Path) -> None:
    out = tmp_path / 'report'
    assert _jaw_lab(capsys, 'report', str(run_folder / 'bag'), '--out', str(out))[0] == 0
    good = _contents(out)
    broken = tmp_path / 'broken_bag'
    broken.mkdir()
    mcap = next((run_folder / 'bag').glob('*.mcap'))
    (broken / mcap.name).write_bytes(mcap.read_bytes()[:len(mcap.read_bytes()) // 2])  # an unclosed, cut file
    code, line = _jaw_lab(capsys, 'report', str(broken), '--out', str(out), '--overwrite')
    assert code == 1 and line.startswith(f'jaw-lab report: the earlier output in {out} is kept as it was')
    assert _contents(out) == good
    kept = [p for p in tmp_path.iterdir() if p.name.startswith('report.incomplete-')]
    assert len(kept) == 1 and str(broken) in (kept[0] / 'report.md').read_text()
    code, _ = _jaw_lab(capsys, 'report', str(run_folder / 'bag'), '--out', str(out), '--overwrite')
    assert code == 0 and json.loads((out / MARKER_FILE).read_text()) == {'command': 'report'}


@pytest.mark.parametrize('option', ['--c3d', '--trc', '--csv'])
def test_export_refuses_an_existing_file_unless_overwrite(capsys, tmp_path: Path, run_folder: Path,
                                                          option: str) -> None:
    path = tmp_path / f'motion.{option[2:]}'
    path.write_bytes(b'an unrelated file')
    code, line = _jaw_lab(capsys, 'export', str(run_folder / 'bag'), option, str(path))
    assert code == 2 and line == f'jaw-lab export: {option} {path}: exists; choose another file or add --overwrite'
    assert path.read_bytes() == b'an unrelated file'
    assert _jaw_lab(capsys, 'export', str(run_folder / 'bag'), option, str(path), '--overwrite')[0] == 0
    assert read_tracking(path).n == 5  # 50 ms at 100 Hz, read back by the project's own reader
    body = [path.with_suffix('.body.csv')] if option == '--trc' else []  # a TRC's markers' body coordinates
    assert sorted(tmp_path.iterdir()) == sorted([path, *body])  # no partial file left
    code, line = _jaw_lab(capsys, 'export', str(run_folder / 'bag'), option, str(tmp_path))
    assert code == 2 and line == f'jaw-lab export: {option} {tmp_path}: is a folder; give a file name'


@pytest.mark.parametrize('command', ['report', 'replay', 'export', 'bag'])
@pytest.mark.parametrize('what', ['missing', 'not_a_bag', 'empty_folder'])
def test_a_missing_or_non_bag_input_is_refused_before_anything_is_written(capsys, tmp_path: Path, command: str,
                                                                          what: str) -> None:
    given = tmp_path / what
    if what == 'not_a_bag':
        given.write_text('t_s,x\n0,1\n')
    elif what == 'empty_folder':
        given.mkdir()
    argv = {'report': ['report', str(given), '--out', str(tmp_path / 'r')], 'replay': ['replay', str(given)],
            'export': ['export', str(given), '--csv', str(tmp_path / 'r.csv')], 'bag': ['bag', 'repair', str(given)]}
    code, line = _jaw_lab(capsys, *argv[command])
    why = {'missing': f'{given}: no such bag folder or file',
           'not_a_bag': f'{given}: not an MCAP file (no MCAP magic at its start)',
           'empty_folder': f'{given}: neither metadata.yaml nor an .mcap file in the folder'}[what]
    assert code == 2 and line == f'jaw-lab {"bag" if command == "bag" else command}: {why}'
    assert sorted(p.name for p in tmp_path.iterdir()) == ([what] if what != 'missing' else [])


def test_every_output_path_is_checked_before_anything_runs(capsys, tmp_path: Path) -> None:
    user = tmp_path / 'my_folder'
    user.mkdir()
    (user / 'notes.txt').write_text('mine')
    track = tmp_path / 'track.csv'
    track.write_text('never read')
    unwritable = '/proc/jaw_lab_out'
    cases = [(['stream', str(track), '--out', str(user)], f'--out {user}: output folder exists and is not empty'),
             (['stream', str(track), '--out', unwritable], f'--out {unwritable}: cannot write in /proc'),
             (['validate', '--out', unwritable], f'--out {unwritable}: cannot write in /proc'),
             (['validate', '--out', str(user)], f'--out {user}: output folder exists and is not empty'),
             (['experiments', '--out', unwritable], f'--out {unwritable}: cannot write in /proc'),
             (['compare', str(user), str(user), '--out', unwritable], f'--out {unwritable}: cannot write in /proc'),
             (['study', str(track.with_name('s.yaml')), '--out', str(user)],
              f'--out {user}: not a study folder (none of study.yaml, results.parquet, fit.json)'),
             (['run', 'rest_to_open', '--no-ros', '--out', unwritable], f'--out {unwritable}: cannot write in /proc')]
    track.with_name('s.yaml').write_text(yaml.safe_dump(tiny_spec()))
    for argv, why in cases:
        code, line = _jaw_lab(capsys, *argv)
        assert code == 2 and line.startswith(f'jaw-lab {argv[0]}: {why}'), (argv, line)
    assert _contents(user) == {'notes.txt': b'mine'}
    assert sorted(p.name for p in tmp_path.iterdir()) == ['my_folder', 's.yaml', 'track.csv']


def _bad_muscle_config(tmp_path: Path) -> Path:
    path = tmp_path / 'bad.yaml'
    path.write_text(yaml.safe_dump({'controller': {'bounds': {'XYZ': [0.0, 0.5]}}}))
    return path


@pytest.mark.parametrize('argv', [['run', 'rest_to_open', '--no-ros'], ['run', 'rest_to_open'],
                                  ['run', 'clench_ip', '--processes'], ['experiments']])
def test_an_unknown_muscle_in_a_config_is_refused_before_anything_starts(capsys, tmp_path: Path,
                                                                        argv: list[str]) -> None:
    config = _bad_muscle_config(tmp_path)
    code, line = _jaw_lab(capsys, *argv, '--config', str(config), '--out', str(tmp_path / 'out'))
    assert code == 2 and line.startswith(f"jaw-lab {argv[0]}: {config}: controller.bounds: unknown muscle 'XYZ'")
    assert not (tmp_path / 'out').exists()


def test_an_unknown_muscle_in_one_study_run_refuses_the_study(capsys, tmp_path: Path) -> None:
    spec = tiny_spec()
    spec['patients'][1]['bounds'] = {'XYZ': [0.0, 0.3]}
    path = tmp_path / 'study.yaml'
    path.write_text(yaml.safe_dump(spec))
    code, line = _jaw_lab(capsys, 'study', str(path), '--out', str(tmp_path / 'out'), '--quiet')
    assert code == 2 and "controller.bounds: unknown muscle 'XYZ'" in line and 'stiff' in line
    assert not (tmp_path / 'out').exists()


def test_an_option_the_task_does_not_take_names_the_tasks_that_do(capsys, tmp_path: Path) -> None:
    code, line = _jaw_lab(capsys, 'run', 'rest_to_open', '--no-ros', '--bite-force-N', '50',
                          '--out', str(tmp_path / 'out'))
    assert code == 2 and line == ('jaw-lab run: --bite-force-N: task rest_to_open does not take it; the tasks '
                                  'that do: clench_dev10, clench_dev15, clench_ip, clench_release')
    assert not (tmp_path / 'out').exists()


def test_a_second_run_into_a_locked_folder_is_refused_and_mixes_nothing(capsys, tmp_path: Path) -> None:
    out = tmp_path / 'run'
    with output_folder(out, 'run') as folder:  # the first run, still writing
        (folder.path / 'summary.json').write_text('{"status": "incomplete"}')
        code, line = _jaw_lab(capsys, 'run', 'rest_to_open', '--no-ros', '--duration-s', '0.01', '--out', str(out),
                              '--overwrite')
        assert code == 2 and f'--out {out}: another jaw-lab command (pid' in line
        assert _contents(out) == {MARKER_FILE: b'{"command": "run"}', 'summary.json': b'{"status": "incomplete"}'}
        folder.commit()
    assert _jaw_lab(capsys, 'run', 'rest_to_open', '--no-ros', '--duration-s', '0.01', '--out', str(out),
                    '--overwrite')[0] == 0
    assert json.loads((out / 'summary.json').read_text())['status'] == 'complete'


#: Runs ``jaw-lab`` in a Python where rclpy cannot be imported (as after ``pip install .`` without ``[ros]``).
WITHOUT_RCLPY = ('import sys\n'
                 'class NoRclpy:\n'
                 '    @staticmethod\n'
                 '    def find_spec(name, path=None, target=None):\n'
                 '        if name.partition(".")[0] == "rclpy":\n'
                 '            raise ModuleNotFoundError(f"No module named {name!r}", name=name)\n'
                 'sys.meta_path.insert(0, NoRclpy)\n'
                 'from jaw_tasks.app.cli import main\n'
                 'sys.exit(main(sys.argv[1:]))\n')


@pytest.mark.parametrize(('argv', 'instead'), [(['run', 'rest_to_open'], ' (or --no-ros)'),
                                               (['stream', 'track.csv'], ''),
                                               (['experiments'], '')])
def test_without_the_ros_extra_the_graph_is_refused_before_anything_is_created(tmp_path: Path, argv: list[str],
                                                                               instead: str) -> None:
    (tmp_path / 'track.csv').write_text('never read')
    done = subprocess.run([sys.executable, '-c', WITHOUT_RCLPY, *argv, '--out', 'out'], cwd=tmp_path,
                          capture_output=True, text=True, env=checkout_env(), timeout=300)
    assert done.returncode == 2, done.stderr
    assert done.stderr.strip() == (f"jaw-lab {argv[0]}: the ROS graph needs `pip install 'jaw_lab[ros]'`{instead}; "
                                   'rclpy is not installed')
    assert sorted(p.name for p in tmp_path.iterdir()) == ['track.csv']


@pytest.mark.slow
def test_a_bag_cut_in_its_last_step_is_reported_with_its_complete_steps_and_marked(capsys, tmp_path: Path) -> None:
    """Issue 25 item 12: a run stopped in its last step (its activations recorded, its muscles not)."""
    task = make_task('clench_ip', duration_s=0.05, force_ramp_s=0.02)
    bag = record_library_run(task, tmp_path / 'cut', skip={'/jaw/muscles': 49}).bag
    code = main(['report', str(bag), '--out', str(tmp_path / 'report')])
    assert code == 0 and 'incomplete runs: cut' in capsys.readouterr().out
    mark = 'INCOMPLETE: truncated: the last 1 of 50 recorded steps lack messages; 49 reported'
    assert mark in (tmp_path / 'report' / 'report.md').read_text()
    run = json.loads((tmp_path / 'report' / 'summary.json').read_text())['runs']['cut']
    assert run['n_steps'] == 49 and run['incomplete'].startswith('truncated')


def test_a_full_disk_still_marks_summary_json_incomplete_and_names_the_file(tmp_path: Path) -> None:
    """Issue 25 item 11, the writer's side: the temporary copy lands on /dev/full (the kernel's ENOSPC)."""
    write_status(tmp_path, INCOMPLETE, STARTED_REASON, task='rest_to_open')
    (tmp_path / '.summary.json.tmp').symlink_to('/dev/full')
    write_status(tmp_path, INCOMPLETE, 'disk full: bag_0.mcap', task='rest_to_open')
    assert read_status(tmp_path) == (INCOMPLETE, 'disk full: bag_0.mcap')  # written in the earlier file's place
    assert not (tmp_path / '.summary.json.tmp').exists()  # the partial copy removed
    (tmp_path / '.summary.json.tmp').symlink_to('/dev/full')
    with pytest.raises(OSError, match='No space left on device') as err:
        write_status(tmp_path, COMPLETE)  # a complete status is never written half
    assert err.value.filename == str(tmp_path / 'summary.json')
    assert read_status(tmp_path) == (INCOMPLETE, 'disk full: bag_0.mcap')


@pytest.fixture
def small_disk(tmp_path: Path) -> Iterator[Path]:
    """A 2 MB tmpfs (needs the right to mount, as root in a container)."""
    mount = tmp_path / 'small_disk'
    mount.mkdir()
    if subprocess.run(['mount', '-t', 'tmpfs', '-o', 'size=2m', 'tmpfs', str(mount)], capture_output=True).returncode:
        pytest.skip('cannot mount a tmpfs here; the /dev/full test covers the writer')
    try:
        yield mount
    finally:
        subprocess.run(['umount', str(mount)], check=True)


@pytest.mark.ros
@pytest.mark.slow
def test_a_run_that_fills_the_disk_says_so_in_one_line_and_stays_marked(small_disk: Path) -> None:
    """Issue 25 item 11: 2 s of recording do not fit in 2 MB."""
    out = small_disk / 'run'
    done = subprocess.run([sys.executable, '-m', 'jaw_tasks.app.cli', 'run', 'rest_to_open', '--duration-s', '2',
                           '--out', str(out)], capture_output=True, text=True, env=checkout_env(), timeout=900)
    assert done.returncode == 1 and 'Traceback' not in done.stderr, done.stderr
    line = done.stderr.strip().splitlines()[-1]  # the disk fills while the bag is written or as it is closed
    assert line.startswith('jaw-lab run: rest_to_open: the graph failed (exit 1): ')
    assert 'bag_0.mcap' in line and 'No space left on device' in line, line
    status, reason = read_status(out)
    assert status == INCOMPLETE and 'bag_0.mcap' in reason and 'No space left on device' in reason
    assert incomplete_reason(out / 'bag').startswith('its writer did not close the bag')


def _child_running(parent: int, module: str) -> int | None:
    """The pid of ``parent``'s child process running ``python -m module``, if there is one (Linux /proc)."""
    children = Path(f'/proc/{parent}/task/{parent}/children')
    for pid in (children.read_text().split() if children.exists() else ()):
        try:
            if module in Path(f'/proc/{pid}/cmdline').read_bytes().decode(errors='replace').split('\0'):
                return int(pid)
        except FileNotFoundError:  # it ended meanwhile
            continue
    return None


@pytest.mark.ros
@pytest.mark.slow
def test_a_recorder_killed_during_start_up_gives_a_one_line_reason(tmp_path: Path) -> None:
    """Issue 25 item 13: Ctrl-C reaches the recorder process while it imports (its traceback is many lines)."""
    out = tmp_path / 'run'
    proc = subprocess.Popen([sys.executable, '-m', 'jaw_tasks.app.cli', 'run', 'rest_to_open', '--processes',
                             '--duration-s', '0.05', '--out', str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=checkout_env())
    try:
        recorder = None
        while recorder is None and proc.poll() is None:  # killed once seen, before it has opened its bag
            recorder = _child_running(proc.pid, 'jaw_tasks.ros.nodes.recorder')
        assert recorder is not None and not (out / 'bag').exists(), 'the recorder was not seen starting'
        os.kill(recorder, signal.SIGINT)
        _, stderr = proc.communicate(timeout=600)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 1, stderr
    status, reason = read_status(out)
    assert status == INCOMPLETE and '\n' not in reason and 'recorder' in reason, reason
    assert stderr.strip().splitlines()[-1].startswith('jaw-lab run: rest_to_open: the graph failed (exit 1): ')
