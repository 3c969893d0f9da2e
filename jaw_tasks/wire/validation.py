"""Validate what a subscription decodes: a bad message is a typed rejection with a reason, never a crash.

``/jaw/target_pose`` is the motion-capture hook: it will receive tracker glitches. A
:class:`TargetPoseGuard` checks each raw ``geometry_msgs/PoseStamped`` (decodable, frame id
``skull``, finite position and quaternion, unit quaternion within :data:`QUATERNION_TOLERANCE`,
stamps increasing, no faster than :data:`MAX_TARGET_SPEED_M_S` from the previous accepted target)
and returns either the pose, or a :class:`Rejection` together with the previous accepted pose at
the rejected stamp (the target is held, so a lock-step graph goes on). It counts rejections, and
after more than ``max_consecutive`` bad frames in a row it says the stream is :attr:`exhausted`
(the node then ends the run). No ROS here: the nodes call it from their callbacks.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from jaw_sim.rotations import matrix_from_quaternion_xyzw
from jaw_sim.state import JawState
from jaw_tasks.core.errors import TaskError
from jaw_tasks.wire.messages import (
    FRAME_ID,
    STATE,
    TARGET_POSE,
    pose_values_from_cdr,
    state_from_cdr,
)

Array = NDArray[np.float64]

#: Largest ``| |q| - 1 |`` of an accepted quaternion (a tracker's rounding is far below).
QUATERNION_TOLERANCE = 1e-3
#: Fastest accepted target movement between two frames, m/s (jaw movements stay below 0.5 m/s).
MAX_TARGET_SPEED_M_S = 2.0
#: Bad frames in a row that a run survives (the previous target is held meanwhile).
MAX_CONSECUTIVE_BAD_FRAMES = 50


class MessageRejectedError(TaskError):
    """A message was refused; ``reason`` says why (the message names the topic and stamp)."""

    def __init__(self, topic: str, reason: str, t_ns: int | None = None) -> None:
        self.topic, self.reason, self.t_ns = topic, reason, t_ns
        at = '' if t_ns is None else f' at t = {t_ns * 1e-9:.6f} s'
        super().__init__(f'{topic}{at}: {reason}')


class Rejection(NamedTuple):
    """One refused message: its topic, stamp (None if it could not be read) and the reason."""

    topic: str
    t_ns: int | None
    reason: str

    def __str__(self) -> str:
        """``/jaw/target_pose at t = 0.012000 s: <reason>``."""
        return str(MessageRejectedError(self.topic, self.reason, self.t_ns))


class PoseSample(NamedTuple):
    """A target pose: stamp (ns), rotation and body-frame origin (m)."""

    t_ns: int
    R: Array
    p_m: Array


class Checked(NamedTuple):
    """What :meth:`TargetPoseGuard.check` made of a message.

    ``pose`` is the message's pose, or for a rejected message with a readable stamp the previous
    accepted pose at that stamp (held), or None; ``rejection`` is None for an accepted message.
    """

    pose: PoseSample | None
    rejection: Rejection | None


_FIELDS = ('position.x', 'position.y', 'position.z', 'orientation.x', 'orientation.y', 'orientation.z',
           'orientation.w')


def check_pose_stamped(data: bytes, *, quaternion_tolerance: float = QUATERNION_TOLERANCE) -> PoseSample:
    """The pose of a raw PoseStamped, or MessageRejectedError (decodable, frame id, stamp, finite, unit quaternion).

    Plain-float checks on the decoded tuple: it runs on the controller's critical path (a guarded frame took
    33 µs against 16 µs for :func:`~jaw_tasks.wire.messages.pose_from_cdr` alone, timeit, loaded 2-core machine).
    """
    try:
        t_ns, frame_id, values = pose_values_from_cdr(data)
    except TaskError as err:
        raise MessageRejectedError(TARGET_POSE, f'does not decode as geometry_msgs/PoseStamped: {err}') from err
    if t_ns < 0:
        raise MessageRejectedError(TARGET_POSE, f'negative stamp {t_ns} ns')
    if frame_id != FRAME_ID:
        raise MessageRejectedError(TARGET_POSE, f'frame_id {frame_id!r} is not {FRAME_ID!r}', t_ns)
    if not all(map(math.isfinite, values)):
        bad = ', '.join(f'{n} = {v!r}' for n, v in zip(_FIELDS, values) if not math.isfinite(v))
        raise MessageRejectedError(TARGET_POSE, f'not finite: {bad}', t_ns)
    norm = math.hypot(*values[3:])  # inf for a huge component: refused below
    if not abs(norm - 1.0) <= quaternion_tolerance:
        raise MessageRejectedError(TARGET_POSE, f'quaternion norm {norm:.6g} is not 1 within {quaternion_tolerance:g}',
                              t_ns)
    # R from the quaternion as received, as pose_from_cdr does (the kernel normalises): bit-equal to the library loop
    return PoseSample(t_ns, matrix_from_quaternion_xyzw(np.array(values[3:])), np.array(values[:3]))


def check_state(data: bytes, com_body_m: Array) -> tuple[int, JawState]:
    """Stamp (ns) and state of a raw ``/jaw/state``, or MessageRejectedError (does not decode, or not finite)."""
    try:
        t_ns, state = state_from_cdr(data, com_body_m)
    except TaskError as err:
        raise MessageRejectedError(STATE, f'does not decode as nav_msgs/Odometry: {err}') from err
    # math.isfinite over lists: 2 µs, against 14 µs for np.isfinite over concatenated arrays (bench_graph.py)
    pose_ok = all(map(math.isfinite, state.R.ravel().tolist())) and all(map(math.isfinite, state.com_m.tolist()))
    twist_ok = all(map(math.isfinite, state.v_m_s.tolist())) and all(map(math.isfinite, state.omega_rad_s.tolist()))
    bad = [name for name, ok in (('pose', pose_ok), ('twist', twist_ok)) if not ok]
    if bad or t_ns < 0:
        raise MessageRejectedError(STATE, f'not finite: {" and ".join(bad)}' if bad else f'negative stamp {t_ns} ns')
    return t_ns, state


class TargetPoseGuard:
    """Checks a stream of raw ``/jaw/target_pose`` messages; see the module docstring.

    Parameters
    ----------
    max_consecutive : int
        Bad frames in a row after which :attr:`exhausted` is True.
    max_speed_m_s : float
        Fastest accepted movement of the target origin from the previous accepted target, m/s.
    quaternion_tolerance : float
        Largest ``| |q| - 1 |`` accepted.
    """

    def __init__(self, max_consecutive: int = MAX_CONSECUTIVE_BAD_FRAMES,
                 max_speed_m_s: float = MAX_TARGET_SPEED_M_S,
                 quaternion_tolerance: float = QUATERNION_TOLERANCE) -> None:
        self.max_consecutive, self.max_speed_m_s = max_consecutive, max_speed_m_s
        self.quaternion_tolerance = quaternion_tolerance
        self.rejected = self.consecutive = 0
        self.last: PoseSample | None = None
        self.last_rejection: Rejection | None = None

    @property
    def exhausted(self) -> bool:
        """True once more than ``max_consecutive`` frames in a row were rejected."""
        return self.consecutive > self.max_consecutive

    def check(self, data: bytes) -> Checked:
        """Accept the pose in ``data`` or reject it (counted; the previous pose held at its stamp)."""
        try:
            pose = check_pose_stamped(data, quaternion_tolerance=self.quaternion_tolerance)
            self._check_against_last(pose)
        except MessageRejectedError as err:
            return self._reject(Rejection(TARGET_POSE, err.t_ns, err.reason))
        self.last, self.consecutive = pose, 0
        return Checked(pose, None)

    def _check_against_last(self, pose: PoseSample) -> None:
        last = self.last
        if last is None:
            return
        if pose.t_ns <= last.t_ns:
            raise MessageRejectedError(TARGET_POSE, f'stamp does not increase (previous target at '
                                  f't = {last.t_ns * 1e-9:.6f} s)', pose.t_ns)
        dt_s = (pose.t_ns - last.t_ns) * 1e-9
        moved_m = math.dist(pose.p_m.tolist(), last.p_m.tolist())  # on lists: 20x faster than on arrays
        if moved_m > self.max_speed_m_s * dt_s:
            raise MessageRejectedError(TARGET_POSE, f'moved {moved_m:.4g} m in {dt_s:.4g} s from the previous target '
                                  f'(limit {self.max_speed_m_s:g} m/s)', pose.t_ns)

    def _reject(self, rejection: Rejection) -> Checked:
        self.rejected += 1
        self.consecutive += 1
        self.last_rejection = rejection
        held = None
        if self.last is not None and rejection.t_ns is not None and rejection.t_ns > self.last.t_ns:
            held = PoseSample(rejection.t_ns, self.last.R, self.last.p_m)
        return Checked(held, rejection)
