"""jaw_tasks.core.stream_run: late-answer bursts, latency compensation and the monitor in the stream loop."""
from __future__ import annotations

import itertools

import numpy as np

from jaw_inverse.settings import ControllerConfig
from jaw_tasks.core.loop import RunConfig
from jaw_tasks.core.postures import posture
from jaw_tasks.core.stream_run import StreamTask, burst_pattern, run_stream
from jaw_tasks.core.summary import summarize
from tests.support.mocap_streams import incisor_b, tracker_samples, true_pose
from tests.support.stream_cases import H, _stream


def _task(quantise=True, duration_s=1.0):
    return StreamTask('mocap67', posture('REST'), _stream(tracker_samples(duration_s, quantise)), duration_s,
                      frame_point_m=incisor_b())


def _errors(series):
    b = incisor_b()
    truth = np.array([R @ b + p for R, p in (true_pose(t) for t in series['t_s'])])
    return (np.linalg.norm(series['incisor_m'] - series['target_incisor_m'], axis=1),
            np.linalg.norm(series['incisor_m'] - truth, axis=1))


LATE = burst_pattern(1000, 0.2, 32, seed=0)


def test_burst_pattern_is_deterministic_with_the_asked_fraction_and_longest_burst():
    late = burst_pattern(20000, 0.2, 32, seed=0)
    assert np.array_equal(late, burst_pattern(20000, 0.2, 32, seed=0)) and not late[0]
    assert 0.17 < late.mean() < 0.23
    edges = np.flatnonzero(np.diff(np.r_[0, late.astype(int), 0]))
    bursts = edges[1::2] - edges[::2]
    assert bursts.max() == 32 and bursts.min() == 1


def test_67hz_quantised_stream_with_late_bursts_stays_bounded_at_1ms():
    """Bound: incisor within 0.5 mm of the stream (max) and 1 mm of the unquantised movement."""
    config = RunConfig(h_s=H, controller=ControllerConfig(chase_time_s=0.015))
    series, report = run_stream(_task(), config, late=LATE, compensate_latency=True)
    assert report.error is None and series.n == 1000 and report.late_steps == LATE.sum() == 210
    assert report.compensated_steps == LATE[:-1].sum()
    assert np.array_equal(series['late'] > 0, LATE)  # the series marks the injected late steps
    longest = max(len(list(run)) for late, run in itertools.groupby(LATE) if late)
    assert summarize(series)['late_steps'] == {'count': 210, 'fraction': 0.21, 'longest_burst': longest}
    assert 1 < longest <= 32
    assert report.stream_events['interpolated'] == 1000 and not report.monitor_counts
    to_stream, to_truth = _errors(series)
    assert to_stream.max() < 0.5e-3 and to_stream.mean() < 0.05e-3
    assert to_truth.max() < 1e-3 and to_truth.mean() < 0.3e-3  # 0.01 rad quantisation ~ 0.5 mm at the incisor
    assert np.abs(series['twist'][:, 3:]).max() < 3.0  # rad/s; the movement's peak is ~0.7 rad/s


def test_without_compensation_bursts_spin_the_deadbeat_loop_out_and_the_monitor_stops_it():
    """Chase time = h, late bursts: the fragment spins up within 0.1 s (every QP 'optimal');
    the same late fraction in isolated steps stays bounded."""
    config = RunConfig(h_s=H)
    series, report = run_stream(_task(), config, late=LATE)
    assert report.error is not None and 'max_angular_speed_rad_s' in report.error
    assert series.n < 150 and set(series.qp_status) == {'optimal'}
    isolated = burst_pattern(1000, 0.2, 1, seed=0)
    series, report = run_stream(_task(duration_s=0.3), config, late=isolated[:300])
    assert report.error is None and _errors(series)[0].max() < 1e-3
