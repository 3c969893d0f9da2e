"""jaw_tasks.core.output_paths: output folders and files are checked first, locked, and never destroy data.

Everything runs on the real file system; the lock is taken by a second real process.
"""
from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from jaw_tasks.core.errors import InputError
from jaw_tasks.core.output_paths import (
    MARKER_FILE,
    check_out_dir,
    check_out_file,
    folder_writer,
    output_folder,
    replaced_file,
)
from tests.support.paths import checkout_env


def _contents(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob('*')) if p.is_file()}


def _earlier_report(out: Path) -> dict[str, bytes]:
    with output_folder(out, 'report') as folder:
        (folder.path / 'report.md').write_text('the good report')
        folder.commit()
    return _contents(out)


def test_a_new_folder_is_written_in_place_and_marked_with_its_command(tmp_path: Path) -> None:
    out = tmp_path / 'new' / 'deeper'
    with output_folder(out, 'run') as folder:
        assert folder.path == out and not folder.staged
        (folder.path / 'summary.json').write_text('{}')
        folder.commit()
    assert folder_writer(out) == 'run'
    assert json.loads((out / MARKER_FILE).read_text()) == {'command': 'run'}
    assert sorted(p.name for p in tmp_path.joinpath('new').iterdir()) == ['deeper']  # the lock file is gone


def test_overwrite_swaps_the_new_output_in_only_at_commit(tmp_path: Path) -> None:
    out = tmp_path / 'report'
    _earlier_report(out)
    with output_folder(out, 'report', overwrite=True) as folder:
        assert folder.staged and folder.path.parent == out.parent
        (folder.path / 'report.md').write_text('the new report')
        assert (out / 'report.md').read_text() == 'the good report'  # untouched while the new one is written
        folder.commit()
    assert (out / 'report.md').read_text() == 'the new report'
    assert sorted(p.name for p in tmp_path.iterdir()) == ['report']  # no staging or old copy left
    assert folder.relocated(folder.path / 'report.md') == out / 'report.md'


def test_a_failing_command_leaves_the_earlier_output_intact_and_keeps_its_own_beside(tmp_path: Path) -> None:
    out = tmp_path / 'report'
    before = _earlier_report(out)
    notices: list[str] = []
    with pytest.raises(RuntimeError, match='bag unreadable'):
        with output_folder(out, 'report', overwrite=True, notice=notices.append) as folder:
            (folder.path / 'report.md').write_text('(0 of 1 bags)')
            raise RuntimeError('bag unreadable')
    assert _contents(out) == before
    assert folder.kept is not None and folder.kept.name.startswith('report.incomplete-')
    assert (folder.kept / 'report.md').read_text() == '(0 of 1 bags)'
    assert len(notices) == 1 and str(out) in notices[0] and str(folder.kept) in notices[0]


@pytest.mark.parametrize(('writer', 'why'), [(None, f'not a jaw-lab output folder (no {MARKER_FILE})'),
                                             ('run', 'written by `jaw-lab run`')])
def test_overwrite_refuses_anything_but_an_earlier_output_of_the_same_command(tmp_path: Path, writer: str | None,
                                                                             why: str) -> None:
    out = tmp_path / 'thesis'
    out.mkdir()
    (out / 'chapter1.tex').write_text('precious')
    if writer is not None:
        (out / MARKER_FILE).write_text(json.dumps({'command': writer}))
    before = _contents(out)
    with pytest.raises(InputError) as err:
        check_out_dir(out, 'report', overwrite=True)
    assert str(err.value) == f'--out {out}: {why}; --overwrite replaces only an earlier `jaw-lab report` output'
    assert _contents(out) == before


def test_an_output_holding_or_inside_an_input_is_refused_even_with_overwrite(tmp_path: Path) -> None:
    run = tmp_path / 'run'
    (run / 'bag').mkdir(parents=True)
    (run / MARKER_FILE).write_text(json.dumps({'command': 'report'}))  # even a folder the same command wrote
    with pytest.raises(InputError, match=re.escape(f'--out {run}: holds the input {run / "bag"} of this command')):
        check_out_dir(run, 'report', overwrite=True, inputs=[run / 'bag'])
    with pytest.raises(InputError, match='is inside the input'):
        check_out_dir(run / 'bag' / 'report', 'report', inputs=[run / 'bag'])
    assert (run / 'bag').is_dir()


def test_a_non_empty_folder_without_overwrite_and_a_file_are_refused(tmp_path: Path) -> None:
    (tmp_path / 'full').mkdir()
    (tmp_path / 'full' / 'x').write_text('x')
    (tmp_path / 'a_file').write_text('keep me')
    with pytest.raises(InputError, match='exists and is not empty; choose another --out or add --overwrite'):
        check_out_dir(tmp_path / 'full', 'run')
    with pytest.raises(InputError, match='exists and is not a folder'):
        check_out_dir(tmp_path / 'a_file', 'run')
    with pytest.raises(InputError, match=re.escape(f'{tmp_path / "a_file"} is not a folder')):
        check_out_dir(tmp_path / 'a_file' / 'sub', 'run')
    check_out_dir(tmp_path / 'empty_or_new', 'run')
    assert not (tmp_path / 'empty_or_new').exists()  # a check creates nothing


def test_an_unwritable_place_is_refused_naming_it(tmp_path: Path) -> None:
    with pytest.raises(InputError, match='--out /proc/jaw_lab_out: cannot write in /proc'):
        check_out_dir(Path('/proc/jaw_lab_out'), 'validate')
    with pytest.raises(InputError, match=re.escape('--csv /proc/x.csv: cannot write in /proc')):
        check_out_file(Path('/proc/x.csv'), option='--csv')


def test_a_second_process_is_refused_while_the_folder_is_locked(tmp_path: Path) -> None:
    out = tmp_path / 'run'
    second = ('import sys\nfrom pathlib import Path\nfrom jaw_tasks.core.output_paths import output_folder\n'
              'from jaw_tasks.core.errors import InputError\n'
              'try:\n    with output_folder(Path(sys.argv[1]), "run", overwrite=True):\n        pass\n'
              'except InputError as err:\n    print(err)\n    sys.exit(2)\n')
    with output_folder(out, 'run') as folder:
        (folder.path / 'first.txt').write_text('first run')
        done = subprocess.run([sys.executable, '-c', second, str(out)], capture_output=True, text=True,
                              env=checkout_env(), timeout=120)
        folder.commit()
    assert done.returncode == 2, done.stderr
    assert done.stdout.strip() == (f'--out {out}: another jaw-lab command (pid {os.getpid()}) is writing there; '
                                   'wait for it or choose another --out')
    assert _contents(out) == {MARKER_FILE: b'{"command": "run"}', 'first.txt': b'first run'}
    done = subprocess.run([sys.executable, '-c', second, str(out)], capture_output=True, text=True,
                          env=checkout_env(), timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr  # free once the first let go


def test_an_output_file_is_refused_if_it_exists_and_replaced_whole(tmp_path: Path) -> None:
    path = tmp_path / 'motion.c3d'
    path.write_bytes(b'unrelated data')
    with pytest.raises(InputError, match=re.escape(f'--c3d {path}: exists; choose another file or add --overwrite')):
        check_out_file(path, option='--c3d')
    with pytest.raises(InputError, match='is a folder'):
        check_out_file(tmp_path, option='--c3d')
    check_out_file(path, overwrite=True, option='--c3d')
    with pytest.raises(OSError):
        with replaced_file(path) as partial:
            assert partial.suffix == '.c3d' and partial.parent == tmp_path
            partial.write_bytes(b'half')
            raise OSError(28, 'No space left on device', str(partial))
    assert path.read_bytes() == b'unrelated data' and sorted(tmp_path.iterdir()) == [path]
    with replaced_file(path) as partial:
        partial.write_bytes(b'new motion')
    assert path.read_bytes() == b'new motion' and sorted(tmp_path.iterdir()) == [path]


def test_a_command_refused_before_writing_leaves_no_folder(tmp_path: Path) -> None:
    out = tmp_path / 'run'
    with pytest.raises(InputError, match='probe without its point'):
        with output_folder(out, 'stream'):
            raise InputError('probe without its point')
    assert sorted(tmp_path.iterdir()) == []
    with pytest.raises(InputError):
        with output_folder(out, 'stream') as folder:
            (folder.path / 'bag').mkdir()  # something written: kept, for the user to see
            raise InputError('failed later')
    assert sorted(p.name for p in out.iterdir()) == [MARKER_FILE, 'bag']
