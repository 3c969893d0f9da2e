"""`jaw-lab experiments` end to end, and Ctrl-C at any phase leaving a folder marked partial."""
from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from jaw_tasks.app.commands_analysis import EXPERIMENT_TASKS
from jaw_tasks.app.paper_experiments import CLENCHES, CONTACT_TASKS, MOVEMENTS, run_experiments
from jaw_tasks.bag.reader import BagError, read_bag
from jaw_tasks.bag.status import bag_mark
from jaw_tasks.core.errors import TaskError
from jaw_tasks.core.tasks import make_task
from tests.support.paths import checkout_env


def recorded_activations(bag: Path) -> bool:
    """Whether the bag being written at ``bag`` holds an activation message yet (its complete chunks)."""
    try:
        return read_bag(bag, allow_truncated=True).message_count('/jaw/activations') > 0
    except BagError:  # no file yet, or not even its header written
        return False


def interrupt_experiments(out: Path, args: list[str], trigger: str,
                          ready: Callable[[], bool] | None = None) -> tuple[int, str, str]:
    """Start ``jaw-lab experiments``; SIGINT it after a stdout line containing ``trigger``.

    With ``ready``, the signal waits (up to 120 s) until ``ready()`` is true: a phase whose start
    depends on the machine's speed (kernels compiling) is interrupted once it is under way.
    """
    proc = subprocess.Popen([sys.executable, '-u', '-m', 'jaw_tasks.app.cli', 'experiments', '--out', str(out), *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=checkout_env())
    lines = []
    try:
        assert proc.stdout is not None
        for line in proc.stdout:
            lines.append(line)
            if trigger in line:
                deadline = time.monotonic() + 120
                while ready is not None and not ready() and time.monotonic() < deadline:
                    time.sleep(0.05)
                proc.send_signal(signal.SIGINT)
                break
        else:
            pytest.fail(f'no {trigger!r} in the output: {"".join(lines)}')
        rest, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return proc.returncode, ''.join(lines) + rest, err


def test_cli_task_choices_are_the_experiments() -> None:
    assert EXPERIMENT_TASKS == MOVEMENTS + CLENCHES + CONTACT_TASKS


@pytest.mark.ros
@pytest.mark.slow
def test_the_contact_section_runs_bilateral_and_one_sided_through_the_graph(tmp_path: Path) -> None:
    result = run_experiments(tmp_path / 'exp', progress=lambda _: None, tasks=['clench_release'], duration_s=0.45)
    assert result.ok, result.failures
    assert list(result.bags) == ['clench_release_bilateral', 'clench_release_one_sided']
    rows = {line.split('|')[1].strip(): [c.strip() for c in line.split('|')[2:-1]]
            for line in result.report.markdown.read_text().splitlines() if line.startswith('| clench_release_')}
    bilateral, one_sided = rows['clench_release_bilateral'], rows['clench_release_one_sided']
    assert bilateral[5] == 'never' and float(bilateral[-1]) > 1.0  # the bilateral bite plane holds the teeth shut
    assert float(one_sided[4]) >= 0.0 and 0.29 <= float(one_sided[5]) <= 0.31  # released at 0.3 s, then apart
    assert float(one_sided[-1]) < 0.01
    assert float(one_sided[0]) >= 0.0 and float(one_sided[2]) >= 0.0  # the joint and the wall push only


@pytest.mark.ros
@pytest.mark.slow
@pytest.mark.parametrize('phase, args, trigger', [
    ('graph', ['--tasks', 'rest_to_open', '--duration-s', '60'], 'rest_to_open: ROS graph run'),
    ('capacity', ['--tasks', 'clench_ip'], 'clench_ip: capacity search'),
    ('report', ['--tasks', 'rest_to_open', '--duration-s', '0.05'], '] report'),
])
def test_sigint_leaves_the_folder_marked_partial(tmp_path: Path, phase: str, args: list[str], trigger: str) -> None:
    out = tmp_path / 'exp'
    ready = {'graph': lambda: recorded_activations(out / 'rest_to_open' / 'bag'), 'capacity': None,
             'report': (out / 'report' / 'summary.json').exists}[phase]  # the report marked as being written
    code, stdout, stderr = interrupt_experiments(out, args, trigger, ready)
    assert code == 130, (stdout, stderr)
    assert 'Traceback' not in stdout + stderr and 'SystemError' not in stderr, stderr
    assert stderr.strip().splitlines()[-1] == 'jaw-lab experiments: interrupted (Ctrl-C or SIGTERM)'
    status = json.loads((out / 'summary.json').read_text())
    assert status['status'] == 'incomplete' and status['reason'].startswith('interrupted')
    stage = {'graph': 'rest_to_open: ROS graph run', 'capacity': 'clench_ip: capacity search',
             'report': '(report)'}[phase]
    assert stage in status['reason'], status['reason']
    bags = sorted(p.parent for p in out.glob('*/bag/metadata.yaml'))
    for bag in bags:  # every closed bag reads back whole
        contents = read_bag(bag)
        assert not contents.truncated and contents.message_count() > 0
    if phase == 'graph':  # the run that was stopped: closed by its recorder, marked incomplete
        assert bags == [out / 'rest_to_open' / 'bag'] and bag_mark(bags[0]) == ('incomplete', 'interrupted')
    if phase == 'report':
        assert bag_mark(out / 'rest_to_open' / 'bag') == ('complete', '')
        assert json.loads((out / 'report' / 'summary.json').read_text())['status'] == 'incomplete'


@pytest.mark.ros
@pytest.mark.slow
def test_sigint_while_the_bag_is_decoded_keeps_the_bag_and_says_so(tmp_path: Path) -> None:
    """``jaw-lab run``: Ctrl-C after the graph closed the bag (metadata.yaml written), while it is decoded."""
    out = tmp_path / 'run'
    env = checkout_env()
    proc = subprocess.Popen([sys.executable, '-m', 'jaw_tasks.app.cli', 'run', 'rest_to_open', '--duration-s', '3',
                             '--out', str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        deadline = time.monotonic() + 120
        while not (out / 'bag' / 'metadata.yaml').exists() and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.005)
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, (stdout, stderr)
    assert 'Traceback' not in stdout + stderr
    status = json.loads((out / 'summary.json').read_text())
    assert status['status'] == 'incomplete' and 'the bag is complete' in status['reason']
    assert stderr.strip().splitlines()[-1].startswith('jaw-lab run: rest_to_open: interrupted')
    assert read_bag(out / 'bag').message_count() > 3000 and bag_mark(out / 'bag') == ('complete', '')


@pytest.mark.slow
@pytest.mark.ros
def test_experiments_end_to_end(tmp_path: Path) -> None:
    lines: list[str] = []
    result = run_experiments(tmp_path / 'exp', progress=lines.append)
    assert result.ok, result.failures
    clenches = [f'{name}_{kind}' for name in ('clench_dev15', 'clench_dev10', 'clench_ip')
                for kind in ('capacity', 'paper')]
    contacts = [f'{name}_{kind}' for name in CONTACT_TASKS for kind in ('bilateral', 'one_sided')]
    assert list(result.bags) == ['rest_to_open', 'open_to_close', *clenches, *contacts]
    assert [r.label for r in result.report.runs] == list(result.bags)
    for found in result.capacities:
        paper_N = make_task(found.task_name).bite_force_N
        assert found.capacity_N >= paper_N  # the paper's targets are held
        bite = {r.label: r.summary for r in result.report.runs}[f'{found.task_name}_capacity']['bite_force_N']
        assert bite['target'] == pytest.approx(found.capacity_N)
        assert bite['hold_max_abs_error'] <= 0.02 * found.capacity_N  # held through the graph too
    assert lines[0].startswith('[1/16') and str(result.report.html) in lines[-1]
    text = result.report.markdown.read_text()
    assert 'Bite-force capacity' in text and 'clench_ip_capacity' in text
    assert "capacity search: paper's clench target (N), not a capacity" in text  # relabelled: a target
    findings = json.loads(result.report.summary_json.read_text())['findings']['Bite-force capacity per posture']
    assert [f['values']['capacity_N'] for f in findings if 'capacity_N' in f['values']] == [
        c.capacity_N for c in result.capacities]
    with pytest.raises(TaskError, match='not empty'):
        run_experiments(tmp_path / 'exp')
