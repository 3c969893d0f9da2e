"""jaw_tasks.analysis.run_findings: each finding's numbers equal an independent computation from the recording.

References: the bag read by an independent MCAP reader (mcap_ros2: activations, constraint forces,
diagnostics) and the library's own series of the recorded run (incisor and target), each
evaluated here by plain loops.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from jaw_tasks.analysis.findings import INFO, PROBLEM, WARNING
from jaw_tasks.analysis.report import report_run
from jaw_tasks.analysis.run_findings import SATURATED, TRACKING_TOLERANCE_M, capacity_findings
from jaw_tasks.core.tasks import make_task
from tests.support.report_cases import LibraryRun


def _messages(bag: Path, topic: str) -> list:
    (mcap,) = bag.glob('*.mcap')
    with mcap.open('rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        return [msg for _, _, _, msg in reader.iter_decoded_messages(topics=[topic])]


def _stamp_s(msg) -> float:
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def _activations(bag: Path) -> tuple[np.ndarray, list[str], np.ndarray]:
    msgs = _messages(bag, '/jaw/activations')
    return np.array([_stamp_s(m) for m in msgs]), list(msgs[0].name), np.array([list(m.position) for m in msgs])


def _finding(run, start: str):
    (found,) = [f for f in run.findings if f.text.startswith(start)]
    return found


@pytest.fixture(scope='module')
def reported(runs: dict[str, LibraryRun], tmp_path_factory: pytest.TempPathFactory) -> dict:
    out = tmp_path_factory.mktemp('findings')
    return {name: report_run(run.bag, name, out) for name, run in runs.items()}


def test_saturated_muscles_and_their_times_are_the_recorded_activations(runs, reported) -> None:
    t, names, act = _activations(runs['open_to_close'].bag)
    h = t[1] - t[0]
    finding = _finding(reported['open_to_close'], 'saturated')
    expected = {}
    for j, name in enumerate(names):
        steps = [i for i in range(len(t)) if act[i, j] >= SATURATED]
        if steps:
            expected[name] = (t[steps[0]], t[steps[-1]] + h, h * len(steps))
    assert expected, 'the 0.3 s OPEN->CLOSE saturates some muscle: the check has something to check'
    assert finding.level == WARNING
    assert {k.split('.')[0] for k in finding.values} == set(expected)
    for name, (first, last, total) in expected.items():
        assert finding.values[f'{name}.from_s'] == pytest.approx(first, abs=1e-9)
        assert finding.values[f'{name}.to_s'] == pytest.approx(last, abs=1e-9)
        assert finding.values[f'{name}.total_s'] == pytest.approx(total, abs=1e-9)
        assert f'{name} {first:.3f}–{last:.3f} s' in finding.text
    clench = _finding(reported['clench_dev15'], 'no muscle saturated')
    _, _, clench_act = _activations(runs['clench_dev15'].bag)
    assert clench_act.max() < SATURATED
    assert clench.values['highest_pct'] == pytest.approx(100 * clench_act.max(), abs=1e-9)


def test_where_tracking_left_its_target_is_the_library_run_s(runs, reported) -> None:
    lib = runs['open_to_close'].series
    distance = [float(np.sqrt(sum((a - b) ** 2 for a, b in zip(lib['incisor_m'][i], lib['target_incisor_m'][i]))))
                for i in range(lib.n)]
    left = next(i for i, d in enumerate(distance) if d > TRACKING_TOLERANCE_M)
    worst = int(np.argmax(distance))
    finding = _finding(reported['open_to_close'], 'left its target')
    assert finding.level == WARNING
    assert finding.values['left_at_s'] == pytest.approx(lib['t_s'][left], abs=1e-9)
    assert finding.values['max_error_mm'] == pytest.approx(1e3 * distance[worst], abs=1e-9)
    assert finding.values['max_error_t_s'] == pytest.approx(lib['t_s'][worst], abs=1e-9)
    assert f'up to {1e3 * distance[worst]:.2f} mm at {lib["t_s"][worst]:.3f} s' in finding.text
    _, names, act = _activations(runs['open_to_close'].bag)  # saturated while away: from leaving to the worst
    meanwhile = [n for j, n in enumerate(names) if any(act[i, j] >= SATURATED for i in range(left, worst + 1))]
    assert meanwhile and finding.text.endswith('saturated meanwhile: ' + ', '.join(meanwhile))
    clench = _finding(reported['clench_dev15'], 'tracked')
    clench_lib = runs['clench_dev15'].series
    largest = max(np.linalg.norm(clench_lib['incisor_m'] - clench_lib['target_incisor_m'], axis=1))
    assert clench.level == INFO and largest <= TRACKING_TOLERANCE_M
    assert clench.values['max_error_mm'] == pytest.approx(1e3 * largest, abs=1e-9)


def test_the_bite_force_finding_is_the_recorded_bite_plane_force(runs, reported) -> None:
    run = reported['clench_dev15']
    forces = _messages(runs['clench_dev15'].bag, '/jaw/constraint_forces')
    t = np.array([_stamp_s(m) for m in forces])
    bite = np.array([m.effort[list(m.name).index('RBITE')] for m in forces])
    hold = [b for ti, b in zip(t, bite) if ti >= run.hold_from_s]
    target = make_task('clench_dev15').bite_force_N
    finding = _finding(run, 'bite force')
    assert finding.values['hold_mean_N'] == pytest.approx(np.mean(hold), abs=1e-9)
    assert finding.values['target_N'] == pytest.approx(target, abs=1e-12)
    assert finding.values['relative_mean'] == pytest.approx((np.mean(hold) - target) / target, abs=1e-12)
    assert f'bite force {np.mean(hold):.1f} N held' in finding.text
    assert not any(f.text.startswith('bite force') for f in reported['open_to_close'].findings)


def test_qp_and_status_findings_count_the_recorded_diagnostics(runs, reported) -> None:
    for name, run in reported.items():
        diagnostics = _messages(runs[name].bag, '/jaw/inverse/diagnostics')
        statuses = [d.status[0].message for d in diagnostics]
        finding = _finding(run, 'QP:')
        assert finding.values['non_optimal_steps'] == sum(s != 'optimal' for s in statuses)
        assert finding.level == (PROBLEM if finding.values['non_optimal_steps'] else INFO)
        status = run.findings[0]
        duration_s = runs[name].task.duration_s
        assert status.level == INFO and status.text == f'complete: {len(statuses)} steps, {duration_s:.3f} s'


def test_capacity_findings_put_the_paper_s_target_beside_the_capacity(reported) -> None:
    clench = reported['clench_dev15']
    capacity_N = 1.01 * clench.summary['bite_force_N']['target']  # as if the search had found 1 % more
    group = capacity_findings({'clench_dev15': (capacity_N, capacity_N + 1.0)},
                              {'clench_dev15_capacity': clench.summary})
    posture, run = group.findings
    paper_N = make_task('clench_dev15').bite_force_N
    assert posture.values == {'capacity_N': capacity_N, 'limit_N': capacity_N + 1.0}
    assert f'the paper reports no capacity for DEV15, only its clench target {paper_N:.0f} N' in posture.text
    hold = clench.summary['bite_force_N']['hold_mean']
    assert run.values['relative'] == pytest.approx((hold - capacity_N) / capacity_N, abs=1e-12)
    assert run.level == INFO  # about -1 %: within the search's 2 %


@pytest.mark.ros
def test_a_stream_run_stopped_by_the_monitor_is_reported_stopped_when_and_why(tmp_path: Path) -> None:
    """From 0.1 s the file says the jaw turned 180 deg: the controller's monitor stops the graph."""
    from jaw_sim.rotations import exp_so3
    from jaw_tasks.core.postures import posture
    from jaw_tasks.io.formats import write_tracking
    from jaw_tasks.io.recording import TrackingRecording
    from jaw_tasks.ros.stream_graph import run_stream_graph

    rest = posture('REST')
    t = np.arange(0.0, 0.3, 0.01)
    R = np.array([exp_so3(np.array([np.pi if ti >= 0.1 else 0.0, 0.0, 0.0])) @ rest.R for ti in t])
    write_tracking(TrackingRecording(t, R=R, p_m=np.array([rest.p_m] * len(t)), point='body_origin'),
                   tmp_path / 'flip.csv')
    graph = run_stream_graph(tmp_path / 'flip.csv', tmp_path / 'run')
    assert graph.errors, 'the monitor stopped the run'
    (tmp_path / 'report').mkdir()
    run = report_run(graph.bag_path, 'flip', tmp_path / 'report')
    errors = [(d.header.stamp.sec + 1e-9 * d.header.stamp.nanosec, d.status[0].message)
              for d in _messages(graph.bag_path, '/jaw/inverse/diagnostics') if d.status[0].level == 2]  # ERROR
    assert errors, 'the controller recorded why it stopped'
    stopped = run.findings[0]
    assert stopped.level == PROBLEM
    assert stopped.values['stopped_at_s'] == pytest.approx(errors[0][0], abs=1e-9)
    assert stopped.text.startswith(f'stopped at {errors[0][0]:.3f} s after {run.series.n} steps: ')
    assert errors[0][1] in stopped.text and 'implausible for a jaw' in stopped.text
