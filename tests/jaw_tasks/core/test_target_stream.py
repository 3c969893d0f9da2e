"""jaw_tasks.core.target_stream: SE(3) interpolation, bounded extrapolation, hold, condyle paths."""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from jaw_sim.model import build_model
from jaw_sim.rotations import exp_so3
from tests.support.stream_cases import H, _stream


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


def test_interpolating_the_condyle_keeps_it_on_its_path_where_the_origin_path_does_not():
    model = build_model()
    b = model.body_points_m[model.point_index('right_condyle')]
    R1 = exp_so3(np.array([0.4, 0.0, 0.0]))
    samples = [(0.0, np.eye(3), np.zeros(3)), (0.01, R1, b - R1 @ b)]  # a turn about the condyle
    about_condyle, about_origin = _stream(samples, point_m=b).pose_at(0.005), _stream(samples).pose_at(0.005)
    np.testing.assert_allclose(about_condyle.R @ b + about_condyle.p_m, b, atol=1e-15)
    assert np.linalg.norm(about_origin.R @ b + about_origin.p_m - b) > 1e-3
    np.testing.assert_allclose(about_condyle.R, about_origin.R, atol=1e-15)
