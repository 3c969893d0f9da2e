"""A run exported as a tracking file, read back, fitted and tracked again (library loop)."""
from __future__ import annotations

from functools import lru_cache

import numpy as np
import pytest

from jaw_sim.model import build_model
from jaw_tasks.core.loop import run_task
from jaw_tasks.core.postures import posture
from jaw_tasks.core.stream_run import StreamTask, run_stream
from jaw_tasks.core.target_stream import TargetStream
from jaw_tasks.core.tasks import make_task
from jaw_tasks.io.export import recording_from_series
from jaw_tasks.io.formats import read_tracking, write_tracking
from jaw_tasks.io.poses import recording_poses
from jaw_tasks.io.recording import TrackingFileError

H = 1e-3


@lru_cache(maxsize=1)
def rest_to_open():
    return run_task(make_task('rest_to_open'))


def _track(poses, duration_s):
    model = build_model()
    stream = TargetStream(point_m=model.body_points_m[model.point_index('lower_incisor')])
    for t, R, p in zip(poses.times_s, poses.R, poses.p_m):
        stream.add(t, R, p)
    task = StreamTask('replayed', posture('REST'), stream, duration_s, frame_point_m=stream.point_m)
    return run_stream(task)


@pytest.mark.parametrize('suffix', ['c3d', 'trc', 'csv'])
def test_export_read_back_fit_counts_dropouts_exactly(tmp_path, suffix):
    model = build_model()
    series = rest_to_open()
    recording = recording_from_series(series, model, 100.0, noise_m=0.2e-3, drop_fraction=0.05, seed=3)
    assert recording.n == 50 and np.isnan(recording.markers_m).any(axis=(1, 2)).sum() == round(0.05 * 50)
    write_tracking(recording, tmp_path / f'run.{suffix}')
    back = read_tracking(tmp_path / f'run.{suffix}')
    np.testing.assert_allclose(back.markers_m, recording.markers_m, rtol=1e-6, atol=1e-9)
    if suffix == 'trc':  # TRC carries neither body coordinates nor poses
        with pytest.raises(TrackingFileError, match='without body coordinates'):
            recording_poses(back, model)
        return
    poses = recording_poses(back, model)
    assert poses.dropout.sum() == 2 and poses.dropout.tolist() == np.isnan(recording.markers_m[:, 0, 0]).tolist()
    t = series['t_s']
    truth = np.stack([np.interp(back.times_s, t, series['incisor_m'][:, k]) for k in range(3)], axis=1)
    incisor_b = model.body_points_m[model.point_index('lower_incisor')]
    fitted = np.einsum('nij,j->ni', poses.R, incisor_b) + poses.p_m
    error = np.linalg.norm(fitted - truth, axis=1)[~poses.dropout]
    tolerance = 1e-9 if suffix == 'csv' else 0.6e-3  # csv: the exact pose columns; c3d: fitted to noisy markers
    assert error.max() < tolerance


def test_noisy_export_tracked_within_0_3_mm_of_the_noise_free_one(tmp_path):
    model = build_model()
    series = rest_to_open()
    runs = []
    for noise, drop in ((0.0, 0.0), (0.2e-3, 0.05)):
        recording = recording_from_series(series, model, 100.0, noise_m=noise, drop_fraction=drop, seed=3)
        write_tracking(recording, tmp_path / 'run.c3d')
        poses = recording_poses(read_tracking(tmp_path / 'run.c3d'), model)
        tracked, report = _track(poses, 0.49)
        assert report.error is None and report.stream_events['interpolated'] == 490
        truth = np.stack([np.interp(tracked['t_s'], series['t_s'], series['incisor_m'][:, k]) for k in range(3)], 1)
        runs.append(np.linalg.norm(tracked['incisor_m'] - truth, axis=1).mean())
        (tmp_path / 'run.c3d').unlink()
    assert runs[0] < 0.1e-3 and abs(runs[1] - runs[0]) < 0.3e-3
