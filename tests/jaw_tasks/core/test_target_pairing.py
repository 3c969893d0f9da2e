"""jaw_tasks.core.target_pairing.StampedTargets: streamed targets paired with states by stamp.

The targets are those of a real task (``clench_dev15``'s trajectory and bite force), so the lock-step
pairing is checked against the library's own frame target for the same step.
"""
from __future__ import annotations

import numpy as np
import pytest

from jaw_inverse.errors import TargetError
from jaw_inverse.targets import frame_target_between
from jaw_sim.rotations import exp_so3
from jaw_tasks.core.target_pairing import StampedTargets
from jaw_tasks.core.tasks import make_task

H_S = 1e-3


H_NS = 1_000_000


@pytest.fixture(scope='module')
def clench():
    return make_task('clench_dev15', duration_s=0.05, force_ramp_s=0.02)


def _pose(task, k: int):
    return task.trajectory.pose_at(k * H_S)


def _add(targets: StampedTargets, task, k: int, *, forces: bool = True) -> None:
    targets.add_pose(k * H_NS, *_pose(task, k))
    if forces:
        targets.add_forces(k * H_NS, {'RBITE': task.bite_target_N(k * H_S)})


def test_lock_step_target_is_the_librarys_frame_target_with_the_next_force(clench) -> None:
    targets = StampedTargets(H_S, lock_step=True, awaits_forces=True)
    for k in (10, 11):
        _add(targets, clench, k)
    target = targets.target_for(10 * H_NS)
    expected = frame_target_between(*_pose(clench, 10), *_pose(clench, 11), H_S)
    for got, want in zip(target.frame, expected, strict=True):
        np.testing.assert_array_equal(got, want)
    assert target.constraint_forces_N == {'RBITE': clench.bite_target_N(11 * H_S)}  # the force for t_{i+1}
    assert clench.bite_target_N(11 * H_S) != clench.bite_target_N(10 * H_S)


def test_lock_step_pairs_by_stamp_whatever_the_arrival_order(clench) -> None:
    in_order = StampedTargets(H_S, lock_step=True, awaits_forces=True)
    shuffled = StampedTargets(H_S, lock_step=True, awaits_forces=True)
    for k in range(0, 6):
        _add(in_order, clench, k)
    rng = np.random.default_rng(3)
    for k in rng.permutation(6):
        _add(shuffled, clench, int(k))
    for i in range(5):
        a, b = in_order.target_for(i * H_NS), shuffled.target_for(i * H_NS)
        np.testing.assert_array_equal(a.frame.v_m_s, b.frame.v_m_s)
        np.testing.assert_array_equal(a.frame.p_m, _pose(clench, i)[1])
        assert a.constraint_forces_N == b.constraint_forces_N == {'RBITE': clench.bite_target_N((i + 1) * H_S)}
    assert in_order.target_for(5 * H_NS) is None  # t_6 not there yet


def test_lock_step_waits_for_the_next_pose_and_the_next_force(clench) -> None:
    targets = StampedTargets(H_S, lock_step=True, awaits_forces=True)
    assert targets.target_for(0) is None  # nothing yet
    _add(targets, clench, 0)
    assert targets.target_for(0) is None  # the pose for t_1 is missing
    targets.add_pose(H_NS, *_pose(clench, 1))
    assert targets.target_for(0) is None  # the force target for t_1 is missing
    targets.add_forces(H_NS, {'RBITE': 12.5})
    assert targets.target_for(0).constraint_forces_N == {'RBITE': 12.5}


def test_lock_step_missing_own_pose_waits_and_older_samples_are_dropped(clench) -> None:
    targets = StampedTargets(H_S, lock_step=True, awaits_forces=False)
    for k in (3, 4, 5):
        targets.add_pose(k * H_NS, *_pose(clench, k))
    assert targets.target_for(2 * H_NS) is None  # its own sample t_2 never came: no guessing
    assert targets.target_for(3 * H_NS).constraint_forces_N == {}  # no force target awaited
    assert targets.target_for(3 * H_NS) is None  # answered: t_3 was dropped
    target = targets.target_for(4 * H_NS)
    expected = frame_target_between(*_pose(clench, 4), *_pose(clench, 5), H_S)
    np.testing.assert_array_equal(target.frame.omega_rad_s, expected.omega_rad_s)


def test_lock_step_next_stamp_is_the_next_one_held_not_t_plus_h(clench) -> None:
    """A gap in the stream: the next sample held is the one paired (the frame velocity still over h)."""
    targets = StampedTargets(H_S, lock_step=True, awaits_forces=False)
    for k in (0, 2):
        targets.add_pose(k * H_NS, *_pose(clench, k))
    target = targets.target_for(0)
    expected = frame_target_between(*_pose(clench, 0), *_pose(clench, 2), H_S)
    np.testing.assert_array_equal(target.frame.v_m_s, expected.v_m_s)


def test_lock_step_force_target_without_a_bite_plane_is_refused() -> None:
    targets = StampedTargets(H_S, lock_step=True, awaits_forces=False)
    with pytest.raises(TargetError, match=r"force target for \['RBITE'\] at t = 0.002000 s.*model.bite_planes"):
        targets.add_forces(2 * H_NS, {'RBITE': 50.0})


def test_real_time_uses_the_latest_pose_and_the_velocity_of_the_two_latest_samples() -> None:
    targets = StampedTargets(H_S, lock_step=False, awaits_forces=False)
    assert targets.target_for(0) is None
    R0, p0 = np.eye(3), np.zeros(3)
    targets.add_pose(7 * H_NS, R0, p0)
    alone = targets.target_for(123 * H_NS)  # one sample: its pose, no motion
    np.testing.assert_array_equal(alone.frame.v_m_s, np.zeros(3))
    R1, p1 = exp_so3(np.array([0.0, 0.0, 0.02])), np.array([0.0, -1e-3, 0.0])
    R2, p2 = exp_so3(np.array([0.0, 0.0, 0.05])), np.array([0.0, -4e-3, 0.0])
    targets.add_pose(12 * H_NS, R1, p1)  # motion capture at its own rate: 5 ms apart, then 3 ms
    targets.add_pose(15 * H_NS, R2, p2)
    target = targets.target_for(0)  # any state: the latest
    np.testing.assert_array_equal(target.frame.p_m, p2)
    np.testing.assert_array_equal(target.frame.R, R2)
    np.testing.assert_allclose(target.frame.v_m_s, [0.0, -1.0, 0.0], rtol=1e-12)  # (p2 - p1) / 3 ms
    np.testing.assert_allclose(target.frame.omega_rad_s, [0.0, 0.0, 10.0], rtol=1e-9)


def test_real_time_keeps_only_the_latest_force_target() -> None:
    targets = StampedTargets(H_S, lock_step=False, awaits_forces=True)
    targets.add_pose(0, np.eye(3), np.zeros(3))
    assert targets.target_for(0).constraint_forces_N == {}
    targets.add_forces(5 * H_NS, {'RBITE': 10.0})
    targets.add_forces(3 * H_NS, {'RBITE': 20.0})  # the latest to arrive wins, as a live stream
    assert targets.target_for(0).constraint_forces_N == {'RBITE': 20.0}
