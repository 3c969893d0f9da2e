"""Markers to jaw poses: rigid fits against known poses, static-trial registration, dropouts."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from jaw_tasks.core.tracking import (
    RigidTransform,
    TrackingError,
    body_points_at,
    fit_poses,
    fit_rigid,
    origin_from_point,
    register_static_trial,
)

RNG = np.random.default_rng(2)


#: A splint cluster of four markers in the jaw body frame, m (a few cm in front of the incisors).
CLUSTER_B = np.array([[0.0, -0.09, -0.03], [0.03, -0.1, -0.02], [-0.03, -0.1, -0.02], [0.0, -0.11, 0.0]])


TRACKER = RigidTransform(Rotation.from_rotvec([0.3, -1.2, 0.5]).as_matrix(), np.array([0.4, -0.2, 1.1]))


IP_R, IP_P = np.eye(3), np.zeros(3)


#: Head markers in the skull frame, m.
HEAD_S = np.array([[0.0, 0.05, 0.08], [0.06, 0.0, 0.07], [-0.06, 0.0, 0.07]])


def _tracker_frames(R, p, noise_m=0.0):
    """Cluster and head markers in the tracker frame for jaw poses (R, p) in the skull frame."""
    skull_to_tracker = RigidTransform(TRACKER.R.T, -TRACKER.R.T @ TRACKER.p_m)
    cluster = skull_to_tracker.apply(body_points_at(R, p, CLUSTER_B))
    head = np.broadcast_to(skull_to_tracker.apply(HEAD_S), (len(R), 3, 3))
    markers = np.concatenate([cluster, head], axis=1)
    return markers + RNG.normal(scale=noise_m, size=markers.shape) if noise_m else markers


NAMES = ('c1', 'c2', 'c3', 'c4', 'h1', 'h2', 'h3')


def _poses(n):
    R = Rotation.from_rotvec(np.c_[np.linspace(0, 0.2, n), RNG.normal(scale=0.02, size=(n, 2))]).as_matrix()
    return R, RNG.normal(scale=0.003, size=(n, 3))


def test_fit_rigid_recovers_known_pose_exactly_and_residual_measures_noise():
    R, p = _poses(1)
    fit = fit_rigid(CLUSTER_B, body_points_at(R, p, CLUSTER_B)[0])
    np.testing.assert_allclose(fit.R, R[0], atol=1e-12)
    np.testing.assert_allclose(fit.p_m, p[0], atol=1e-13)
    assert fit.residual_m < 1e-12
    noisy = body_points_at(R, p, CLUSTER_B)[0] + RNG.normal(scale=1e-3, size=(4, 3))
    residual = fit_rigid(CLUSTER_B, noisy).residual_m
    # RMS of the residual of a 6-parameter fit to 12 coordinates: sigma sqrt((12 - 6) / 4) per marker
    assert 0.3e-3 < residual < 2.5e-3
    with pytest.raises(TrackingError, match='lie on a line'):
        fit_rigid(np.c_[np.arange(3.0), np.zeros(3), np.zeros(3)] * 0.01, np.zeros((3, 3)))
    with pytest.raises(TrackingError, match='needs >= 3'):
        fit_rigid(CLUSTER_B[:2], CLUSTER_B[:2])


def test_registration_from_static_trial_then_poses_with_noise_and_dropouts():
    static = _tracker_frames(np.repeat(IP_R[None], 50, axis=0), np.zeros((50, 3)), noise_m=0.2e-3)
    head = dict(zip(('h1', 'h2', 'h3'), HEAD_S))
    reg = register_static_trial(NAMES, static, ('c1', 'c2', 'c3', 'c4'), IP_R, IP_P, skull_markers_m=head)
    np.testing.assert_allclose(reg.tracker_to_skull.R, TRACKER.R, atol=2e-3)  # 0.2 mm / sqrt(50) over ~6 cm
    np.testing.assert_allclose(reg.cluster_body_m, CLUSTER_B, atol=0.2e-3)
    n = 200
    R, p = _poses(n)
    markers = _tracker_frames(R, p, noise_m=0.2e-3)
    markers[10, :1] = np.nan  # one of four cluster markers unseen: still a pose
    markers[20, :3] = np.nan  # one left: dropout
    markers[30, [0, 2]] = np.nan
    markers[30, 1] = np.nan  # one left
    fits = fit_poses(NAMES, markers, reg)
    assert fits.dropout.nonzero()[0].tolist() == [20, 30]
    assert fits.visible[10] == 3 and np.isnan(fits.p_m[20]).all() and np.isnan(fits.residual_m[30])
    ok = ~fits.dropout
    incisor_b = np.array([0.0, -0.085, -0.035])
    error = np.linalg.norm(body_points_at(fits.R[ok], fits.p_m[ok], incisor_b[None])
                           - body_points_at(R[ok], p[ok], incisor_b[None]), axis=2)
    assert error.mean() < 0.5e-3  # markers noisy by 0.2 mm per coordinate
    assert 0.05e-3 < np.nanmean(fits.residual_m) < 0.4e-3


def test_registration_refuses_missing_or_unseen_markers():
    static = _tracker_frames(np.repeat(IP_R[None], 3, axis=0), np.zeros((3, 3)))
    with pytest.raises(TrackingError, match=r"\['c9'\] not in the recording"):
        register_static_trial(NAMES, static, ('c1', 'c2', 'c9'), IP_R, IP_P)
    static[:, 1] = np.nan
    with pytest.raises(TrackingError, match=r"\['c2'\] never seen"):
        register_static_trial(NAMES, static, ('c1', 'c2', 'c3'), IP_R, IP_P)


def test_origin_from_point_inverts_body_points_at():
    R, p = _poses(5)
    b = np.array([0.01, -0.08, 0.02])
    at_point = body_points_at(R, p, b[None])[:, 0]
    np.testing.assert_allclose(np.array([origin_from_point(R[i], at_point[i], b) for i in range(5)]), p, atol=1e-15)


def test_driver_rigid_body_registered_at_ip_gives_the_jaw_pose():
    """A driver reports its splint body in the tracker frame; registered at IP, later poses give the jaw's."""
    from jaw_tasks.core.tracking import (
        body_in_rigid_body,
        compose,
        inverse,
        jaw_pose_from_driver,
    )

    splint_in_body = RigidTransform(Rotation.from_rotvec([0.1, 0.4, -0.2]).as_matrix(), np.array([0.0, -0.1, -0.02]))
    skull_to_tracker = inverse(TRACKER)
    R, p = _poses(3)
    driver = [compose(skull_to_tracker, compose(RigidTransform(R[i], p[i]), splint_in_body)) for i in range(3)]
    at_ip = compose(skull_to_tracker, compose(RigidTransform(IP_R, IP_P), splint_in_body))
    registration = body_in_rigid_body(at_ip, IP_R, IP_P, TRACKER)
    for i in range(3):
        jaw = jaw_pose_from_driver(driver[i], TRACKER, registration)
        np.testing.assert_allclose(jaw.R, R[i], atol=1e-12)
        np.testing.assert_allclose(jaw.p_m, p[i], atol=1e-12)
