"""jaw_tasks.core.trajectories: the quintic profile and geodesic interpolation."""
from __future__ import annotations

import numpy as np

from jaw_sim.rotations import log_so3
from jaw_tasks.core.postures import posture
from jaw_tasks.core.trajectories import PoseTrajectory, quintic


def test_quintic_profile_and_geodesic_interpolation():
    assert quintic(0.0) == 0.0 and quintic(1.0) == 1.0 and quintic(0.5) == 0.5
    h = 1e-6
    assert abs(quintic(h) / h) < 1e-9 and abs((1 - quintic(1 - h)) / h) < 1e-9  # zero end velocity
    start, end = posture('DEV15'), posture('OPEN')
    traj = PoseTrajectory(start, end, 0.5)
    R0, p0 = traj.pose_at(0.0)
    R1, p1 = traj.pose_at(0.5)
    np.testing.assert_allclose(R0, start.R, atol=1e-14)
    np.testing.assert_allclose(R1, end.R, atol=1e-12)
    np.testing.assert_allclose(p1, end.p_m, atol=1e-15)
    Rm, pm = traj.pose_at(0.25)
    # Half way in time is half way along the geodesic: equal angles to both ends.
    a = np.linalg.norm(log_so3(Rm @ start.R.T))
    b = np.linalg.norm(log_so3(end.R @ Rm.T))
    assert abs(a - b) < 1e-12
    np.testing.assert_allclose(pm, 0.5 * (start.p_m + end.p_m), atol=1e-15)
    target = traj.frame_target(0.25, 1e-3)
    R2, p2 = traj.pose_at(0.251)
    np.testing.assert_allclose(target.v_m_s, (p2 - pm) / 1e-3, rtol=1e-12)


def test_chained_legs_run_one_after_the_other_at_rest_at_each_joint():
    from jaw_tasks.core.trajectories import ChainedTrajectory
    close, opened = posture('CLOSE'), posture('OPEN')
    chain = ChainedTrajectory((PoseTrajectory(close, opened, 0.3), PoseTrajectory(opened, close, 0.2)))
    assert chain.duration_s == 0.5
    for t_s, expected_posture in ((0.0, close), (0.3, opened), (0.5, close), (0.7, close)):
        R_t, p_t = chain.pose_at(t_s)
        np.testing.assert_allclose(R_t, expected_posture.R, atol=1e-15)
        np.testing.assert_allclose(p_t, expected_posture.p_m, atol=1e-15)
    np.testing.assert_allclose(chain.pose_at(0.4)[1], PoseTrajectory(opened, close, 0.2).pose_at(0.1)[1], atol=1e-15)
    for t_s in (0.0, 0.3):  # at rest where each leg starts (quintic: the step's mean speed is third order)
        assert np.linalg.norm(chain.frame_target(t_s, 1e-4).v_m_s) < 1e-6
    middle = chain.frame_target(0.15, 1e-4)
    assert np.linalg.norm(middle.v_m_s) > 1e-2
    expected = (chain.pose_at(0.15 + 1e-4)[1] - chain.pose_at(0.15)[1]) / 1e-4
    np.testing.assert_allclose(middle.v_m_s, expected, rtol=1e-9)
