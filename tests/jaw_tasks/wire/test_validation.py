"""jaw_tasks.wire.validation.TargetPoseGuard: never raises, accepts only good frames, holds the target."""
from __future__ import annotations

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from jaw_sim.rotations import quaternion_xyzw
from jaw_tasks.wire import messages as m
from jaw_tasks.wire.validation import MAX_TARGET_SPEED_M_S, TargetPoseGuard
from tests.support.fuzz_cases import EYE, FUZZ, MESSAGES


def _pose(p_m, q_xyzw, t_ns: int, frame: str = m.FRAME_ID) -> bytes:
    from jaw_tasks.wire.cdr import CdrWriter
    w = CdrWriter()
    w.time(t_ns)
    w.string(frame)
    w.doubles([*p_m, *q_xyzw], sequence=False)
    return w.bytes()


FLOATS = st.floats(allow_nan=True, allow_infinity=True, width=64)


@FUZZ
@given(frames=st.lists(st.one_of(
    st.tuples(st.lists(FLOATS, min_size=3, max_size=3), st.lists(FLOATS, min_size=4, max_size=4),
              st.integers(-2**40, 2**40), st.sampled_from([m.FRAME_ID, 'world', ''])).map(lambda a: _pose(*a)),
    MESSAGES), max_size=20))
def test_the_guard_never_raises_and_accepts_only_good_frames(frames: list[bytes]) -> None:
    guard = TargetPoseGuard(max_consecutive=5)
    for data in frames:
        checked = guard.check(data)
        if checked.rejection is None:
            pose = checked.pose
            assert pose is not None and np.isfinite(pose.R).all() and np.isfinite(pose.p_m).all()
            assert np.allclose(pose.R @ pose.R.T, EYE, atol=1e-9)
        else:
            assert checked.rejection.reason
    assert guard.exhausted == (guard.consecutive > 5)


def test_bad_frames_are_rejected_with_their_reason_and_the_target_held() -> None:
    q = quaternion_xyzw(EYE)
    guard = TargetPoseGuard(max_consecutive=2)
    good = guard.check(_pose([0.0, 0.0, 0.0], q, 1_000_000))
    assert good.rejection is None
    cases = [(_pose([math.nan, 0.0, 0.0], q, 2_000_000), 'not finite: position.x = nan'),
             (_pose([0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0], 3_000_000), 'quaternion norm 0 is not 1 within 0.001'),
             (_pose([1.0, 0.0, 0.0], q, 4_000_000),
              f'moved 1 m in 0.003 s from the previous target (limit {MAX_TARGET_SPEED_M_S:g} m/s)')]
    for i, (data, reason) in enumerate(cases):
        checked = guard.check(data)
        assert checked.rejection is not None and checked.rejection.reason == reason
        assert checked.pose is not None and checked.pose.t_ns == (i + 2) * 1_000_000  # held at the bad stamp
        assert np.array_equal(checked.pose.p_m, np.zeros(3))
    assert guard.rejected == 3 and guard.exhausted  # 3 in a row > 2
    assert guard.check(_pose([0.001, 0.0, 0.0], q, 5_000_000)).rejection is None
    assert not guard.exhausted and guard.rejected == 3
    for data, reason in ((_pose([0.0] * 3, q, 5_000_000), 'stamp does not increase'),
                         (_pose([0.0] * 3, q, 6_000_000, 'world'), "frame_id 'world' is not 'skull'"),
                         (b'\x00\x01\x00\x00\x01', 'does not decode')):
        rejection = guard.check(data).rejection
        assert rejection is not None and reason in rejection.reason, rejection


@FUZZ
@given(q=st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4).filter(lambda q: math.hypot(*q) > 0.1),
       p=st.lists(st.floats(-0.1, 0.1), min_size=3, max_size=3))
def test_an_accepted_pose_is_bit_equal_to_the_plain_decoders(q: list[float], p: list[float]) -> None:
    """The guard changes nothing of a good frame: the lock-step graph stays equal to the library loop."""
    unit = (np.array(q) / np.linalg.norm(q)).tolist()
    data = _pose(p, unit, 7_000_000)
    checked = TargetPoseGuard().check(data)
    t_ns, R, p_m = m.pose_from_cdr(data)
    assert checked.rejection is None and checked.pose.t_ns == t_ns
    assert np.array_equal(checked.pose.R, R) and np.array_equal(checked.pose.p_m, p_m)


@FUZZ
@given(data=MESSAGES, values=st.lists(FLOATS, min_size=13, max_size=13))
def test_check_state_rejects_what_does_not_decode_or_is_not_finite(data: bytes, values: list[float]) -> None:
    from jaw_sim.state import JawState
    from jaw_tasks.wire.validation import MessageRejectedError, check_state
    for raw in (data, m._odometry_layout().pack(9_000_000, values[:7], values[7:])):
        try:
            _, state = check_state(raw, np.zeros(3))
        except MessageRejectedError as err:
            assert err.topic == m.STATE and err.reason
        else:
            assert isinstance(state, JawState) and np.isfinite(state.R).all() and np.isfinite(state.com_m).all()
