"""Tracking files streamed through the ROS graph by ``mocap_source`` (lock-step, one process)."""
from __future__ import annotations

import dataclasses
import re
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest

from jaw_sim.model import build_model
from jaw_tasks.analysis.report import write_report
from jaw_tasks.analysis.series import series_from_bag
from jaw_tasks.analysis.stream_tracking import stream_tracking
from jaw_tasks.bag.reader import read_bag
from jaw_tasks.core.errors import BagError
from jaw_tasks.core.loop import run_task
from jaw_tasks.core.tasks import make_task
from jaw_tasks.io.export import recording_from_series
from jaw_tasks.io.formats import write_tracking
from jaw_tasks.io.recording import TrackingFileError
from jaw_tasks.ros.nodes.mocap_source import MOCAP_DIAGNOSTICS
from jaw_tasks.ros.stream_graph import run_stream_graph
from jaw_tasks.wire import messages as m
from jaw_tasks.wire.diagnostics import ERROR, OK, WARN, diagnostics_from_cdr
from tests.support.paths import REPO_ROOT
from tests.support.stream_cases import write_incisor_down_csv


@lru_cache(maxsize=1)
def rest_to_open():
    return run_task(make_task('rest_to_open'))


def _export(path: Path, noise_m: float, drop: float):
    recording = recording_from_series(rest_to_open(), build_model(), 100.0, noise_m=noise_m, drop_fraction=drop,
                                      seed=3)
    write_tracking(recording, path)
    return recording


def _error_to_truth(run):
    series = rest_to_open()
    truth = np.stack([np.interp(run.tracking.t_s, series['t_s'], series['incisor_m'][:, k]) for k in range(3)], 1)
    return np.linalg.norm(run.tracking.incisor_m - truth, axis=1)


def test_rest_to_open_c3d_round_trip_through_the_graph(tmp_path: Path) -> None:
    """0.2 mm marker noise and 5 % dropped frames at 100 Hz: mean incisor error within 0.3 mm of the
    noise-free file's; dropouts counted exactly; the same file streamed twice gives identical bags."""
    clean = _export(tmp_path / 'clean.c3d', 0.0, 0.0)
    noisy = _export(tmp_path / 'noisy.c3d', 0.2e-3, 0.05)
    dropped = int(np.isnan(noisy.markers_m[:, 0, 0]).sum())
    assert dropped == 2
    runs = {name: run_stream_graph(tmp_path / f'{name}.c3d', tmp_path / name) for name in ('clean', 'noisy')}
    again = run_stream_graph(tmp_path / 'noisy.c3d', tmp_path / 'again')
    for run in (*runs.values(), again):
        assert run.errors == () and run.steps == 489 and run.late_steps == 0
        assert run.stream_events == {'interpolated': 489}
    assert runs['clean'].dropouts == 0 and runs['clean'].sent == clean.n == 50
    noisy_run = runs['noisy']
    assert noisy_run.dropouts == dropped and noisy_run.sent == noisy.n - dropped
    assert noisy_run.recorded[m.TARGET_POSE] == noisy.n - dropped
    assert noisy_run.published[MOCAP_DIAGNOSTICS] == noisy.n + 1  # a fit residual or a dropout per frame, a summary
    mocap = [diagnostics_from_cdr(r.data) for r in read_bag(noisy_run.bag_path).records.get(MOCAP_DIAGNOSTICS, ())]
    if len(mocap) == noisy.n + 1:  # the recorder discovers the topic (1 s period) and gets its transient history
        assert sum(d.message == 'dropout' and d.level == WARN for d in mocap) == dropped
        residuals = [float(d.values['fit_residual_m']) for d in mocap if d.message == 'fitted']
        # RMS residual of a 6-dof fit to 5 markers with 0.2 mm noise per coordinate: 0.2 sqrt(3 (15 - 6) / 15) mm
        assert len(residuals) == noisy.n - dropped and 0.22e-3 < np.mean(residuals) < 0.32e-3
    clean_error, noisy_error = _error_to_truth(runs['clean']), _error_to_truth(noisy_run)
    assert clean_error.mean() < 0.1e-3
    assert abs(noisy_error.mean() - clean_error.mean()) < 0.3e-3
    assert noisy_run.tracking.error_m.mean() < 0.1e-3  # it tracks the stream it was given
    diagnostics = [diagnostics_from_cdr(r.data) for r in read_bag(noisy_run.bag_path).records[m.DIAGNOSTICS]]
    assert {d.level for d in diagnostics} == {OK} and diagnostics[-1].values['stream.interpolated'] == '489'
    assert diagnostics[-1].values['stream_event'] == 'interpolated'
    series = series_from_bag(noisy_run.bag_path, build_model())  # targets at 100 Hz, interpolated per step
    assert series.n == 489
    np.testing.assert_allclose(series['target_incisor_m'], noisy_run.tracking.target_incisor_m, atol=1e-12)
    write_report([noisy_run.bag_path], tmp_path / 'report')
    assert '489 steps' in (tmp_path / 'report' / 'report.md').read_text()
    states = [[r.data for r in read_bag(run.bag_path).records[topic]] for run in (noisy_run, again)
              for topic in (m.STATE, m.ACTIVATIONS)]
    assert states[0] == states[2] and states[1] == states[3]  # bit-identical


def test_a_file_in_a_tracker_frame_needs_a_registration(tmp_path: Path) -> None:
    recording = recording_from_series(rest_to_open(), build_model(), 100.0)
    write_tracking(recording, tmp_path / 'x.csv')
    text = (tmp_path / 'x.csv').read_text().replace('# frame: skull', '# frame: tracker')
    (tmp_path / 'x.csv').write_text(text)
    with pytest.raises(TrackingFileError, match="frame 'tracker'; give a registration"):
        run_stream_graph(tmp_path / 'x.csv', tmp_path / 'run')


def test_jaw_lab_stream_a_hand_written_csv_then_export_it(tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    """A CSV with incisor positions in mm and quaternions at 50 Hz; the run exported back to CSV."""
    from jaw_tasks.app.cli import main
    from jaw_tasks.io.formats import read_tracking

    model = build_model()
    write_incisor_down_csv(tmp_path / 'down.csv')  # 0.2 s, the incisor moving 1 mm down
    assert main(['stream', str(tmp_path / 'down.csv'), '--out', str(tmp_path / 'run')]) == 0
    printed = capfd.readouterr().out
    assert 'steps 199, late 0; samples 11: sent 11, dropouts 0' in printed
    assert main(['export', str(tmp_path / 'run' / 'bag'), '--csv', str(tmp_path / 'back.csv'), '--rate-hz', '50']) == 0
    back = read_tracking(tmp_path / 'back.csv')
    assert back.n == 10 and back.point == 'lower_incisor' and back.frame == 'skull'
    moved = (back.p_m[-1] - back.p_m[0]) * 1e3  # the simulated incisor followed the stream: 0.9 mm down
    np.testing.assert_allclose(moved, [0.0, 0.0, -0.18 * 5], atol=0.1)
    assert main(['stream', str(tmp_path / 'missing.csv'), '--out', str(tmp_path / 'x')]) == 2
    assert main(['replay', str(tmp_path / 'run' / 'bag'), '--open-loop']) == 0  # the stream run re-simulated
    deviation = re.search(r'largest incisor deviation (\S+) m at t = \S+ s over 199 steps', capfd.readouterr().out)
    assert deviation and float(deviation.group(1)) < 1e-9
    contents = read_bag(tmp_path / 'run' / 'bag')
    late_start = dataclasses.replace(contents, records={**contents.records,
                                                        m.TARGET_POSE: contents.records[m.TARGET_POSE][2:]})
    for analysis in (lambda: stream_tracking(late_start, model), lambda: series_from_bag(late_start, model)):
        with pytest.raises(BagError, match=r'stamped at or before 0\.0000 s, but the first one recorded on '
                                           r'/jaw/target_pose is stamped 0\.0400 s'):
            analysis()  # the recorder missed the first two samples the controller used


def test_mocap_source_yaml_lists_every_declared_default(tmp_path: Path) -> None:
    """config/mocap_source.yaml holds the node's declared defaults (a file given, since one is required)."""
    import rclpy
    import yaml
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    from jaw_tasks.ros.nodes.mocap_source import MocapSourceNode

    _export(tmp_path / 'x.csv', 0.0, 0.0)
    text = yaml.safe_load((REPO_ROOT / 'config' / 'mocap_source.yaml').read_text())
    in_yaml = text['mocap_source']['ros__parameters']
    context = Context()
    rclpy.init(context=context)
    try:
        node = MocapSourceNode(context=context, parameter_overrides=[Parameter('file', value=str(tmp_path / 'x.csv'))])
        declared = {p: node.get_parameter(p).value for p in node.get_parameters_by_prefix('')
                    if p not in ('use_sim_time', 'start_type_description_service')}
        flat = {k: v for k, v in in_yaml.items() if k not in ('model', 'use_sim_time')}
        flat.update({f'model.{k}': v for k, v in in_yaml['model'].items()})
        flat['file'] = str(tmp_path / 'x.csv')
        assert {k: list(v) if k.endswith(('skull', 'body')) else v for k, v in declared.items()} == flat
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


def test_the_controller_monitor_stops_a_stream_flipping_by_180_degrees(tmp_path: Path) -> None:
    """From 0.1 s the file says the jaw turned 180 deg: an ERROR diagnostic names the limit, the graph stops."""
    from jaw_sim.rotations import exp_so3
    from jaw_tasks.core.postures import posture
    from jaw_tasks.io.recording import TrackingRecording

    rest = posture('REST')
    t = np.arange(0.0, 0.3, 0.01)
    R = np.array([exp_so3(np.array([np.pi if ti >= 0.1 else 0.0, 0.0, 0.0])) @ rest.R for ti in t])
    p = np.array([rest.p_m] * len(t))
    write_tracking(TrackingRecording(t, R=R, p_m=p, point='body_origin'), tmp_path / 'flip.csv')
    run = run_stream_graph(tmp_path / 'flip.csv', tmp_path / 'run')
    assert len(run.errors) == 1 and run.errors[0].startswith('inverse_controller: t = 0.09')
    assert 'target exceeds max_' in run.errors[0]
    last = diagnostics_from_cdr(read_bag(run.bag_path).records[m.DIAGNOSTICS][-1].data)
    assert last.level == ERROR and 'implausible for a jaw' in last.message
    assert 90 <= run.steps <= 100
