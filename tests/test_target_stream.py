"""Sampled pose streams as controller targets: SE(3) interpolation, bounded extrapolation, hold,
counts; the closed loop under bursts of late answers; the plausibility monitor."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from jaw_inverse.settings import ControllerConfig
from jaw_sim.model import build_model
from jaw_sim.rotations import exp_so3, log_so3
from jaw_tasks.core.loop import RunConfig
from jaw_tasks.core.plausibility import PlausibilityLimits
from jaw_tasks.core.postures import posture
from jaw_tasks.core.stream_run import StreamTask, burst_pattern, run_stream
from jaw_tasks.core.target_stream import TargetStream
from tests.mocap_streams import incisor_b, tracker_samples, true_pose

H = 1e-3


def _stream(samples, **kw):
    stream = TargetStream(**kw)
    for t, R, p in samples:
        stream.add(t, R, p)
    return stream


def test_interpolation_is_the_se3_geodesic_and_velocity_its_finite_difference():
    R0, R1 = Rotation.from_rotvec([0.1, 0.2, -0.1]), Rotation.from_rotvec([-0.2, 0.3, 0.4])
    p0, p1 = np.array([0.0, 0.01, 0.02]), np.array([0.003, 0.0, 0.021])
    stream = _stream([(0.1, R0.as_matrix(), p0), (0.115, R1.as_matrix(), p1)])
    slerp = Slerp([0.1, 0.115], Rotation.concatenate([R0, R1]))
    for t in (0.1, 0.104, 0.1137, 0.115):
        pose = stream.pose_at(t)
        np.testing.assert_allclose(pose.R, slerp([t]).as_matrix()[0], atol=1e-12)
        np.testing.assert_allclose(pose.p_m, p0 + (t - 0.1) / 0.015 * (p1 - p0), atol=1e-15)
    frame = stream.frame_target(0.104, H)
    np.testing.assert_allclose(frame.v_m_s, (p1 - p0) / 0.015, rtol=1e-9)
    np.testing.assert_allclose(frame.omega_rad_s, (R1 * R0.inv()).as_rotvec() / 0.015, rtol=1e-7)
    assert stream.counts['interpolated'] == 1


def test_extrapolation_is_bounded_by_the_horizon_then_held_and_counted():
    w = np.array([0.0, 0.0, 2.0])  # rad/s
    v = np.array([0.05, 0.0, 0.0])  # m/s
    stream = _stream([(t, exp_so3(w * t), v * t) for t in (0.0, 0.01, 0.02)], horizon_s=0.015)
    ahead = stream.pose_at(0.03)
    assert ahead.event == 'extrapolated'
    np.testing.assert_allclose(ahead.R, exp_so3(w * 0.03), atol=1e-12)
    np.testing.assert_allclose(ahead.p_m, v * 0.03, atol=1e-15)
    for t in (0.036, 0.2):
        held = stream.pose_at(t)
        assert held.event == 'held'
        np.testing.assert_allclose(held.p_m, v * 0.035, atol=1e-15)
        np.testing.assert_allclose(held.R, exp_so3(w * 0.035), atol=1e-12)
    assert np.linalg.norm(stream.frame_target(0.1, H).v_m_s) == 0.0
    assert stream.pose_at(-0.01).event == 'before_first'
    assert not stream.add(0.02, np.eye(3), np.zeros(3)) and not stream.add(0.05, np.full((3, 3), np.nan), np.zeros(3))
    assert stream.counts['out_of_order'] == 1 and stream.counts['dropouts'] == 1 and stream.counts['held'] == 1
    delayed = _stream([(t, np.eye(3), v * t) for t in (0.0, 0.01, 0.02)], delay_s=0.01)
    assert delayed.pose_at(0.025).event == 'interpolated'
    np.testing.assert_allclose(delayed.pose_at(0.025).p_m, v * 0.015, atol=1e-15)


def test_burst_pattern_is_deterministic_with_the_asked_fraction_and_longest_burst():
    late = burst_pattern(20000, 0.2, 32, seed=0)
    assert np.array_equal(late, burst_pattern(20000, 0.2, 32, seed=0)) and not late[0]
    assert 0.17 < late.mean() < 0.23
    edges = np.flatnonzero(np.diff(np.r_[0, late.astype(int), 0]))
    bursts = edges[1::2] - edges[::2]
    assert bursts.max() == 32 and bursts.min() == 1


def _task(quantise=True, duration_s=1.0):
    return StreamTask('mocap67', posture('REST'), _stream(tracker_samples(duration_s, quantise)), duration_s,
                      frame_point_m=incisor_b())


def _errors(series):
    b = incisor_b()
    truth = np.array([R @ b + p for R, p in (true_pose(t) for t in series['t_s'])])
    return (np.linalg.norm(series['incisor_m'] - series['target_incisor_m'], axis=1),
            np.linalg.norm(series['incisor_m'] - truth, axis=1))


LATE = burst_pattern(1000, 0.2, 32, seed=0)


def test_67hz_quantised_stream_with_late_bursts_stays_bounded_at_1ms():
    """Bound: incisor within 0.5 mm of the stream (max) and 1 mm of the unquantised movement."""
    config = RunConfig(h_s=H, controller=ControllerConfig(chase_time_s=0.015))
    series, report = run_stream(_task(), config, late=LATE, compensate_latency=True)
    assert report.error is None and series.n == 1000 and report.late_steps == LATE.sum() == 210
    assert report.compensated_steps == LATE[:-1].sum()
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


def _turning_stream(angle_rad, duration_s, start_s=0.0, about_condyle=False):
    """Rotation about the right condyle's hinge axis to ``angle_rad`` over ``duration_s`` from ``start_s``."""
    rest = posture('REST')
    hinge = log_so3(posture('OPEN').R @ posture('IP').R.T)
    model = build_model()
    condyle_b = model.body_points_m[model.point_index('right_condyle')]
    pivot = rest.R @ condyle_b + rest.p_m
    samples = []
    for t in np.arange(0.0, start_s + duration_s + 0.05, 0.01):
        R = exp_so3(hinge / np.linalg.norm(hinge) * angle_rad * min(max(t - start_s, 0.0) / duration_s, 1.0)) @ rest.R
        samples.append((t, R, pivot - R @ condyle_b))
    return _stream(samples, point_m=condyle_b if about_condyle else None)


@pytest.mark.parametrize('action', ['stop', 'hold'])
def test_monitor_fires_on_a_target_flipping_to_180_degrees(action):
    """From 0.1 s the tracker reports the jaw turned by 180 deg (as a flipped marker assignment would);
    the stream interpolates about the condyle, so the condyle stays on the joint and the rotation is what fires."""
    task = StreamTask('flip', posture('REST'), _turning_stream(np.pi, 0.01, start_s=0.1, about_condyle=True), 0.3,
                      frame_point_m=incisor_b())
    series, report = run_stream(task, RunConfig(), limits=PlausibilityLimits(action=action))
    if action == 'stop':  # the first step of the flip asks for 314 rad/s
        assert report.error.startswith('t = 0.100 s: target exceeds max_incisor_speed_m_s = 1 ')
        assert series.n == 100
    else:
        assert report.error is None and series.n == 300
        assert report.held_target_steps == sum(report.monitor_counts.values()) == 200
        assert report.monitor_counts['max_rotation_rad'] > 150
        assert max(np.linalg.norm(log_so3(Rotation.from_quat(q).as_matrix())) for q in series['quaternion']) < 0.5


def test_a_turn_beyond_the_workspace_is_tracked_least_squares_until_the_error_bound():
    """Turning on at 1 rad/s, the fragment falls behind (no crash, QPs optimal) until the incisor is
    10 mm off its target: the monitor's tracking-error bound ends the run."""
    task = StreamTask('turn', posture('REST'), _turning_stream(np.pi, 3.0), 0.6, frame_point_m=incisor_b())
    series, report = run_stream(task, RunConfig())
    assert 'state exceeds max_tracking_error_m = 0.01' in report.error
    assert set(series.qp_status) == {'optimal'} and 0.1 < series['t_s'][-1] < 0.5
    assert series['position_error_m'][-1] > 5e-3


def test_interpolating_the_condyle_keeps_it_on_its_path_where_the_origin_path_does_not():
    model = build_model()
    b = model.body_points_m[model.point_index('right_condyle')]
    R1 = exp_so3(np.array([0.4, 0.0, 0.0]))
    samples = [(0.0, np.eye(3), np.zeros(3)), (0.01, R1, b - R1 @ b)]  # a turn about the condyle
    about_condyle, about_origin = _stream(samples, point_m=b).pose_at(0.005), _stream(samples).pose_at(0.005)
    np.testing.assert_allclose(about_condyle.R @ b + about_condyle.p_m, b, atol=1e-15)
    assert np.linalg.norm(about_origin.R @ b + about_origin.p_m - b) > 1e-3
    np.testing.assert_allclose(about_condyle.R, about_origin.R, atol=1e-15)
