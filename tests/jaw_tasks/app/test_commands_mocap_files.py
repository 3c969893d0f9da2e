"""``jaw-lab stream``'s file options through the lock-step graph: registration, displacement reading, gaps, refusals;
``jaw-lab export`` files streamed back."""
from __future__ import annotations

import ast
from pathlib import Path

import ezc3d
import numpy as np
import pytest

from jaw_sim.model import build_model
from jaw_tasks.analysis.series import series_from_bag
from jaw_tasks.app.cli import main
from jaw_tasks.bag.reader import read_bag
from jaw_tasks.core.postures import posture
from jaw_tasks.core.tracking import body_points_at
from jaw_tasks.io.c3d import write_c3d
from jaw_tasks.io.csv_tracking import write_csv_tracking
from jaw_tasks.io.formats import read_tracking
from jaw_tasks.io.recording import TrackingRecording
from jaw_tasks.io.registration import transform_values, write_marker_coordinates
from jaw_tasks.ros.nodes.mocap_source import MOCAP_DIAGNOSTICS
from jaw_tasks.wire.diagnostics import diagnostics_from_cdr
from tests.support.mocap_file_cases import (
    CLUSTER_NAMES,
    HEAD_NAMES,
    HEAD_SKULL_M,
    TRACKER_TO_SKULL,
    opening_from_ip,
    static_then_moving,
    write_dropout_csv,
)

STATIC_S, MOVING_S = 0.1, 0.2


def _incisor(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    model = build_model()
    return body_points_at(R, p, model.body_points_m[[model.point_index('lower_incisor')]])[:, 0]


def _source_summary(bag: Path) -> dict[str, str]:
    """The values of mocap_source's summary on /jaw/mocap/diagnostics (its last message)."""
    return diagnostics_from_cdr(read_bag(bag).records[MOCAP_DIAGNOSTICS][-1].data).values


@pytest.mark.ros
def test_a_tracker_frame_c3d_registered_from_a_static_trial_then_exported_and_streamed_back(
        tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    """Issue 23 item 6. A C3D (ezc3d) of jaw and head markers in a tracker frame: a 0.1 s static trial at IP gives the
    registration; each step's target incisor is the true one. The run exported as TRC, C3D and CSV streams back to
    the same motion."""
    recording, R, p = static_then_moving(STATIC_S, MOVING_S)
    write_c3d(recording, tmp_path / 'markers.c3d')
    write_marker_coordinates(tmp_path / 'head.csv', HEAD_NAMES, HEAD_SKULL_M)
    truth = _incisor(R, p)
    assert 1e3 * np.linalg.norm(truth[-1] - truth[0]) > 5.0  # the movement: mm at the incisor
    fitted = main(['stream', str(tmp_path / 'markers.c3d'), '--posture', 'IP', '--static-trial-s', str(STATIC_S),
                   '--skull-marker-coordinates', str(tmp_path / 'head.csv'), '--out', str(tmp_path / 'fitted')])
    printed = capfd.readouterr().out
    assert fitted == 0, printed
    assert 'registration (static_trial): tracker to skull [R | p_m] = ' in printed
    assert f'jaw markers {list(CLUSTER_NAMES)}, RMS residual' in printed
    summary = _source_summary(tmp_path / 'fitted' / 'bag')
    assert summary['registration'] == 'static_trial' and summary['registration_frames'] == str(round(STATIC_S * 100))
    recovered = np.array(ast.literal_eval(summary['tracker_to_skull']))
    np.testing.assert_allclose(recovered, transform_values(TRACKER_TO_SKULL), rtol=0, atol=2e-6)  # float32 C3D
    model = build_model()
    series = series_from_bag(tmp_path / 'fitted' / 'bag', model)
    expected = np.stack([np.interp(series['t_s'], recording.times_s, truth[:, k]) for k in range(3)], axis=1)
    np.testing.assert_allclose(series['target_incisor_m'], expected, rtol=0, atol=1e-6)
    # the transform given as 16 values in a file instead (every marker is then a jaw marker): the same targets
    (tmp_path / 'reg.txt').write_text(' '.join(repr(v) for v in transform_values(TRACKER_TO_SKULL)))
    jaw_only = len(CLUSTER_NAMES)
    write_c3d(TrackingRecording(recording.times_s, frame='tracker', marker_names=CLUSTER_NAMES,
                                markers_m=recording.markers_m[:, :jaw_only]), tmp_path / 'jaw_markers.c3d')
    assert main(['stream', str(tmp_path / 'jaw_markers.c3d'), '--posture', 'IP', '--static-trial-s', str(STATIC_S),
                 '--tracker-to-skull', str(tmp_path / 'reg.txt'), '--out', str(tmp_path / 'given')]) == 0
    given = series_from_bag(tmp_path / 'given' / 'bag', model)
    np.testing.assert_allclose(given['target_incisor_m'], series['target_incisor_m'], rtol=0, atol=1e-6)
    capfd.readouterr()
    # export the fitted run (its simulated motion) in each format and stream it back from IP
    original = series['incisor_m']
    exported = {'trc': [], 'c3d': [], 'csv': []}
    for fmt in exported:
        path = tmp_path / f'back.{fmt}'
        assert main(['export', str(tmp_path / 'fitted' / 'bag'), f'--{fmt}', str(path)]) == 0
        extra = ['--marker-body-coordinates', str(tmp_path / 'back.body.csv')] if fmt == 'trc' else []
        assert main(['stream', str(path), '--posture', 'IP', *extra, '--out', str(tmp_path / f'back_{fmt}')]) == 0
        back = series_from_bag(tmp_path / f'back_{fmt}' / 'bag', model)
        n = min(back.n, series.n)
        np.testing.assert_allclose(back['t_s'][:n], series['t_s'][:n], rtol=0, atol=1e-12)
        exported[fmt] = 1e3 * np.linalg.norm(back['incisor_m'][:n] - original[:n], axis=1)
    printed = capfd.readouterr().out
    assert "back.body.csv: the markers' jaw body coordinates; stream the file back with" in printed
    print({fmt: (e.mean(), e.max()) for fmt, e in exported.items()})
    for fmt, error_mm in exported.items():  # 100 Hz samples of the run, interpolated per step by the stream
        assert error_mm.mean() < 0.02 and error_mm.max() < 0.1, (fmt, error_mm.mean(), error_mm.max())
    # without the body coordinates the TRC is refused, naming the ways to give them
    assert main(['stream', str(tmp_path / 'back.trc'), '--out', str(tmp_path / 'no_body')]) == 2
    assert '--marker-body-coordinates FILE' in capfd.readouterr().err


@pytest.mark.ros
def test_ten_dropouts_in_a_row_are_bridged_in_lock_step_and_a_longer_gap_is_refused(
        tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    """Issue 25 item 4: a CSV with 10 empty rows (0.165 s without a pose) and a C3D whose frames show < 3 markers."""
    path, times_s, missing = write_dropout_csv(tmp_path / 'gap.csv', first_missing=6, n_missing=10)
    assert main(['stream', str(path), '--out', str(tmp_path / 'csv')]) == 0
    printed = capfd.readouterr().out
    assert f'samples {len(times_s)}: sent {len(times_s) - 10}, dropouts 10' in printed
    assert 'gaps bridged: 1, the longest 0.165 s' in printed
    series = series_from_bag(tmp_path / 'csv' / 'bag', build_model())
    gap = (series['t_s'] > times_s[5]) & (series['t_s'] < times_s[16])
    assert gap.sum() > 150  # steps across the gap, each targeting the interpolation of its two ends
    assert main(['stream', str(path), '--max-gap-s', '0.1', '--out', str(tmp_path / 'refused')]) == 2
    assert ('10 dropouts in a row: no pose from t = 0.075 s to t = 0.240 s, a gap of 0.165 s, longer than '
            'max_gap_s = 0.1 s') in capfd.readouterr().err
    assert not (tmp_path / 'refused').exists()
    # the same motion as markers (C3D, body coordinates in the file), 10 frames with only 2 of 5 markers visible
    full_path, _, _ = write_dropout_csv(tmp_path / 'full.csv', first_missing=0, n_missing=0, markers_only=True)
    full = read_tracking(full_path)
    markers = full.markers_m.copy()
    markers[missing, 2:] = np.nan
    model = build_model()
    body = model.body_points_m[[model.point_index(n) for n in full.marker_names]]
    write_c3d(TrackingRecording(full.times_s, marker_names=full.marker_names, markers_m=markers, marker_body_m=body),
              tmp_path / 'occluded.c3d')
    assert main(['stream', str(tmp_path / 'occluded.c3d'), '--out', str(tmp_path / 'c3d')]) == 0
    printed = capfd.readouterr().out
    assert 'dropouts 10' in printed and 'gaps bridged: 1, the longest 0.165 s' in printed


def test_a_two_marker_or_truncated_c3d_is_refused_before_anything_runs(tmp_path: Path,
                                                                      capfd: pytest.CaptureFixture[str]) -> None:
    """Issue 25 items 5 and 6: rc 2, naming the markers found / the frames declared and held; no output folder."""
    t = np.arange(20) / 100.0
    two = np.random.default_rng(4).normal(size=(20, 2, 3)) * 0.01
    write_c3d(TrackingRecording(t, marker_names=('chin', 'nose'), markers_m=two), tmp_path / 'two_markers.c3d')
    assert main(['stream', str(tmp_path / 'two_markers.c3d'), '--out', str(tmp_path / 'two')]) == 2
    assert "2 jaw marker(s) ['chin', 'nose']; a pose needs at least 3 markers" in capfd.readouterr().err
    recording, _, _ = static_then_moving(STATIC_S, MOVING_S)
    write_c3d(recording, tmp_path / 'full.c3d')
    data = (tmp_path / 'full.c3d').read_bytes()
    start = 512 * (ezc3d.c3d(str(tmp_path / 'full.c3d'))['parameters']['POINT']['DATA_START']['value'][0] - 1)
    frame_bytes = 4 * len(recording.marker_names) * 4
    (tmp_path / 'cut.c3d').write_bytes(data[:start + 18 * frame_bytes + 5])
    assert main(['stream', str(tmp_path / 'cut.c3d'), '--static-trial-s', '0.1', '--out', str(tmp_path / 'cut')]) == 2
    assert (f'cut.c3d: the header declares {recording.n} frames, the file holds 18 complete frames'
            in capfd.readouterr().err)
    assert not (tmp_path / 'two').exists() and not (tmp_path / 'cut').exists()
    for option, value in (('--max-gap-s', '0'), ('--static-trial-s', '-1')):
        assert main(['stream', str(tmp_path / 'full.c3d'), option, value, '--out', str(tmp_path / 'x')]) == 2
        assert option in capfd.readouterr().err
    assert main(['stream', str(tmp_path / 'full.c3d'), '--tracker-to-skull', '1,0,0',
                 '--out', str(tmp_path / 'x')]) == 2
    assert '--tracker-to-skull: expected 7 values' in capfd.readouterr().err
    assert not (tmp_path / 'x').exists()


@pytest.mark.ros
def test_displacements_of_the_right_condyle_from_a_csv_drive_the_graph(tmp_path: Path,
                                                                      capfd: pytest.CaptureFixture[str]) -> None:
    """A CSV of the condyle's displacement from IP and the rotation about it: the targets are the true motion."""
    model = build_model()
    t = np.arange(round(MOVING_S * 100) + 1) / 100.0
    R, p = opening_from_ip(t, 0.0, MOVING_S)
    b = model.body_points_m[model.point_index('right_condyle')]
    ip = posture('IP')
    displacement = body_points_at(R, p, b[None])[:, 0] - ip.point_m(b)
    write_csv_tracking(TrackingRecording(t, R=R @ ip.R.T, p_m=displacement, point='right_condyle'),
                       tmp_path / 'disp.csv')
    assert main(['stream', str(tmp_path / 'disp.csv'), '--posture', 'IP', '--displacement-of', 'right_condyle',
                 '--out', str(tmp_path / 'run')]) == 0
    series = series_from_bag(tmp_path / 'run' / 'bag', model)
    truth = _incisor(R, p)
    expected = np.stack([np.interp(series['t_s'], t, truth[:, k]) for k in range(3)], axis=1)
    np.testing.assert_allclose(series['target_incisor_m'], expected, rtol=0, atol=1e-9)
    assert main(['stream', str(tmp_path / 'disp.csv'), '--displacement-of', 'left_condyle',
                 '--out', str(tmp_path / 'other')]) == 2
    assert "says its positions are of 'right_condyle'; displacement_of 'left_condyle' contradicts it" in \
        capfd.readouterr().err
