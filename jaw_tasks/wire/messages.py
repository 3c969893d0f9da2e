"""The graph's topics and the conversions between library objects and ROS messages.

The diagnostics messages have their own module, :mod:`jaw_tasks.wire.diagnostics`.

Frames and conventions (documented in the topic table of docs/graph.md):

* every message is in the frame ``skull`` (the model's world frame, metres);
* ``/jaw/state`` (nav_msgs/Odometry, child frame ``jaw``): ``pose`` is the body-frame pose,
  ``x_world = R x_body + p`` (p = body-frame origin); ``twist.twist`` is the centre-of-mass velocity
  and the angular velocity in **skull axes** (nav_msgs' convention would be child-frame axes; the
  controller needs the exact state, and ``com = p + R com_body`` rebuilds it exactly);
* JointState arrays are always all filled (values that do not apply are NaN), so every message
  has the same layout;
* stamps are sim time: a step from ``t_i`` is stamped ``t_i``; targets for the end of the step
  are stamped ``t_{i+1}``.

Rotations travel as quaternions (``jaw_sim.rotations``, compiled): a pose message rounds ``R`` by
~1e-16 (orthonormalisation), the only difference between the graph and the library loop.
"""
from __future__ import annotations

import math
import struct
from collections.abc import Mapping, Sequence
from functools import lru_cache
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from jaw_sim.rotations import matrix_from_quaternion_xyzw, quaternion_xyzw
from jaw_sim.simulator import StepRecord
from jaw_sim.state import JawState
from jaw_tasks.wire.cdr import CdrError, CdrReader, CdrWriter, FixedLayout, FixedMessage
from jaw_tasks.wire.state_kernels import ODOMETRY_DOUBLES, odometry_values, state_of_values

Array = NDArray[np.float64]

FRAME_ID = 'skull'
CHILD_FRAME_ID = 'jaw'

CLOCK = '/clock'
STATE = '/jaw/state'
MUSCLES = '/jaw/muscles'
CONSTRAINT_FORCES = '/jaw/constraint_forces'
TARGET_POSE = '/jaw/target_pose'
TARGET_FORCES = '/jaw/target_constraint_forces'
ACTIVATIONS = '/jaw/activations'
DIAGNOSTICS = '/jaw/inverse/diagnostics'
SIM_DIAGNOSTICS = '/jaw/simulator/diagnostics'
#: One ``sensor_msgs/TimeReference`` per late step (real time): header stamp = the step's start time,
#: ``time_ref`` = the stamp of the activations the step applied instead (the newest answer it had).
SIM_LATE_STEPS = '/jaw/simulator/late_steps'
MARKERS = '/jaw/markers'
#: ``mocap_source``'s diagnostics: dropouts, gaps, its registration and the summary at the end.
MOCAP_DIAGNOSTICS = '/jaw/mocap/diagnostics'

#: Every topic of the graph and its type.
GRAPH_TOPICS: dict[str, str] = {
    CLOCK: 'rosgraph_msgs/msg/Clock',
    STATE: 'nav_msgs/msg/Odometry',
    MUSCLES: 'sensor_msgs/msg/JointState',
    CONSTRAINT_FORCES: 'sensor_msgs/msg/JointState',
    TARGET_POSE: 'geometry_msgs/msg/PoseStamped',
    TARGET_FORCES: 'sensor_msgs/msg/JointState',
    ACTIVATIONS: 'sensor_msgs/msg/JointState',
    DIAGNOSTICS: 'diagnostic_msgs/msg/DiagnosticArray',
    SIM_DIAGNOSTICS: 'diagnostic_msgs/msg/DiagnosticArray',
    SIM_LATE_STEPS: 'sensor_msgs/msg/TimeReference',
    MARKERS: 'visualization_msgs/msg/MarkerArray',
    MOCAP_DIAGNOSTICS: 'diagnostic_msgs/msg/DiagnosticArray',
}

# --------------------------------------------------------------------------- time

def to_ns(t_s: float) -> int:
    """Sim time in s -> integer ns."""
    return round(t_s * 1e9)


_LEADING_STAMP = frozenset({'rosgraph_msgs/msg/Clock', 'nav_msgs/msg/Odometry', 'sensor_msgs/msg/JointState',
                            'geometry_msgs/msg/PoseStamped', 'diagnostic_msgs/msg/DiagnosticArray',
                            'rcl_interfaces/msg/Log', 'rcl_interfaces/msg/ParameterEvent',
                            'sensor_msgs/msg/TimeReference'})


def cdr_stamp_ns(type_name: str, data: bytes) -> int | None:
    """Header stamp (ns) read straight from raw CDR bytes, or None if the type has none up front.

    Types starting with a ``std_msgs/Header`` or a ``builtin_interfaces/Time`` have it at byte 4
    (after the encapsulation header); a MarkerArray has its first marker's header at byte 8.
    """
    if type_name in _LEADING_STAMP:
        offset = 4
    elif type_name == 'visualization_msgs/msg/MarkerArray' and len(data) >= 16 and data[4:8] != b'\0\0\0\0':
        offset = 8
    else:
        return None
    if len(data) < offset + 8:
        return None
    sec, nanosec = struct.unpack_from('<iI' if data[1] == 1 else '>iI', data, offset)
    return sec * 1_000_000_000 + nanosec if sec >= 0 else None


# --------------------------------------------------------------------------- state and targets
# Encoders return the CDR bytes to publish (``Publisher.publish(bytes)``); decoders take the bytes of
# a raw subscription (see jaw_tasks.wire.cdr for why).

class JointStateData(NamedTuple):
    """A decoded ``sensor_msgs/JointState``: stamp (ns), names and the three arrays."""

    t_ns: int
    names: list[str]
    position: Array
    velocity: Array
    effort: Array


@lru_cache(maxsize=1)
def _clock_layout() -> FixedLayout:
    w = CdrWriter()
    return w.layout(w.time_slot(), [])


@lru_cache(maxsize=1)
def _odometry_layout() -> FixedLayout:
    w = CdrWriter()
    t = w.time_slot()
    w.string(FRAME_ID)
    w.string(CHILD_FRAME_ID)
    pose = w.doubles_slot(7, sequence=False)
    w.zeros(36)
    twist = w.doubles_slot(6, sequence=False)
    w.zeros(36)
    return w.layout(t, [(pose, 7), (twist, 6)])


@lru_cache(maxsize=1)
def _pose_layout() -> FixedLayout:
    w = CdrWriter()
    t = w.time_slot()
    w.string(FRAME_ID)
    return w.layout(t, [(w.doubles_slot(7, sequence=False), 7)])


@lru_cache(maxsize=64)
def _joint_layout(names: tuple[str, ...]) -> FixedLayout:
    w = CdrWriter()
    t = w.time_slot()
    w.string(FRAME_ID)
    w.strings(list(names))
    return w.layout(t, [(w.doubles_slot(len(names)), len(names)) for _ in range(3)])


@lru_cache(maxsize=1)
def _clock_message() -> FixedMessage:
    return FixedMessage(_clock_layout(), {})


@lru_cache(maxsize=1)
def _odometry_message() -> FixedMessage:
    return FixedMessage(_odometry_layout(), {})


@lru_cache(maxsize=1)
def _pose_message() -> FixedMessage:
    return FixedMessage(_pose_layout(), {})


@lru_cache(maxsize=64)
def _joint_message(names: tuple[str, ...], nan_slots: tuple[int, ...]) -> FixedMessage:
    """The preallocated JointState of ``names`` whose slots ``nan_slots`` (0 position, 1 velocity, 2 effort) are NaN."""
    return FixedMessage(_joint_layout(names), {slot: [math.nan] * len(names) for slot in nan_slots})


def _pose_values(R: Array, p_m: Array) -> list[float]:
    return [*p_m.tolist(), *quaternion_xyzw(R).tolist()]


def _pose_of(values: tuple[float, ...] | Array) -> tuple[Array, Array]:
    x = np.asarray(values, dtype=float)
    return matrix_from_quaternion_xyzw(x[3:]), x[:3]


def clock_cdr(t_ns: int) -> bytes:
    """``/clock`` at ``t_ns``."""
    return _clock_message().pack(t_ns)


def odometry_cdr(state: JawState, com_body_m: Array, t_ns: int) -> bytes:
    """``/jaw/state`` of ``state``: body-frame pose, CoM velocity and angular velocity in skull axes."""
    values = odometry_values(np.ascontiguousarray(state.R), state.com_m, state.v_m_s, state.omega_rad_s,
                             com_body_m).tolist()
    return _odometry_message().pack(t_ns, values[:7], values[7:])


def state_from_cdr(data: bytes, com_body_m: Array) -> tuple[int, JawState]:
    """Stamp (ns) and JawState of a ``/jaw/state`` message (``com = p + R com_body``)."""
    layout = _odometry_layout()
    if layout.matches(data):
        block = np.frombuffer(data, dtype='<f8', count=ODOMETRY_DOUBLES, offset=layout.slot_offset(0))
        t_ns = layout.stamp_ns(data)
        R, com, v, w = state_of_values(block, com_body_m)
        return t_ns, JawState(R, com, v, w, t_ns * 1e-9)
    r = CdrReader(data)  # another frame id or child frame: the general reader
    t_ns = r.time()
    r.string()
    r.string()
    pose = tuple(r.doubles(7))
    r.skip_doubles(36)
    twist = tuple(r.doubles(6))
    R, p = _pose_of(pose)
    return t_ns, JawState(R, p + R @ com_body_m, np.array(twist[:3]), np.array(twist[3:]), t_ns * 1e-9)


def pose_cdr(R: Array, p_m: Array, t_ns: int) -> bytes:
    """``/jaw/target_pose``: target body-frame pose at ``t_ns``."""
    return _pose_message().pack(t_ns, _pose_values(R, p_m))


def pose_values_from_cdr(data: bytes) -> tuple[int, str, tuple[float, ...]]:
    """Stamp (ns), frame id and the 7 values (x, y, z, qx, qy, qz, qw) of any ``geometry_msgs/PoseStamped``."""
    fast = _pose_layout().unpack(data)
    if fast is not None:
        t_ns, (pose,) = fast
        return t_ns, FRAME_ID, pose
    r = CdrReader(data)
    t_ns = r.time()
    frame_id = r.string()
    return t_ns, frame_id, tuple(r.doubles(7).tolist())


def pose_from_cdr(data: bytes) -> tuple[int, Array, Array]:
    """Stamp (ns) and ``(R, p_m)`` of any ``geometry_msgs/PoseStamped`` message."""
    t_ns, _, pose = pose_values_from_cdr(data)
    return (t_ns, *_pose_of(pose))


#: ``source`` of a late-step mark.
LATE_STEP_SOURCE = 'held_activations'


def late_step_cdr(t_ns: int, held_ns: int) -> bytes:
    """``/jaw/simulator/late_steps``: the late step from ``t_ns`` applied the activations stamped ``held_ns``."""
    w = CdrWriter()
    w.time(t_ns)
    w.string(FRAME_ID)
    w.time(held_ns)
    w.string(LATE_STEP_SOURCE)
    return w.bytes()


def late_step_from_cdr(data: bytes) -> tuple[int, int]:
    """``(t_ns, held_ns)`` of a ``/jaw/simulator/late_steps`` message: the step's start, the held answer's stamp."""
    r = CdrReader(data)
    t_ns = r.time()
    r.string()
    return t_ns, r.time()


def joint_state_cdr(names: Sequence[str], t_ns: int, position: Any, velocity: Any, effort: Any) -> bytes:
    """A ``sensor_msgs/JointState`` with all arrays filled."""
    return _joint_layout(tuple(names)).pack(t_ns, position, velocity, effort)


def joint_state_from_cdr(data: bytes) -> JointStateData:
    """Decode any ``sensor_msgs/JointState`` (the per-step decoders try their fixed layout first)."""
    r = CdrReader(data)
    t_ns = r.time()
    r.string()
    return JointStateData(t_ns, r.strings(), r.doubles(), r.doubles(), r.doubles())


def forces_cdr(forces_N: Mapping[str, float], t_ns: int) -> bytes:
    """``/jaw/target_constraint_forces``: effort = target force (N) per constraint; position, velocity NaN."""
    return _joint_message(tuple(forces_N), (0, 1)).pack(t_ns, list(forces_N.values()))


def forces_from_cdr(data: bytes, likely_names: Sequence[str] = ()) -> tuple[int, dict[str, float]]:
    """Stamp (ns) and constraint-force targets (N) of a message.

    ``likely_names`` (e.g. those of the previous message; default none, as in a movement task)
    selects a fast path when the message has exactly these names; any other message decodes too.
    """
    fast = _joint_layout(tuple(likely_names)).unpack(data)
    if fast is not None:
        t_ns, (_, _, effort) = fast
        return t_ns, dict(zip(likely_names, effort))
    msg = joint_state_from_cdr(data)
    return msg.t_ns, dict(zip(msg.names, msg.effort.tolist()))


def activations_cdr(names: Sequence[str], activations: Array, t_ns: int) -> bytes:
    """``/jaw/activations``: position = activation in [0, 1]; velocity, effort NaN."""
    return _joint_message(tuple(names), (1, 2)).pack(t_ns, activations)


def activations_from_cdr(data: bytes, names: Sequence[str]) -> tuple[int, Array]:
    """Stamp (ns) and activations in the order ``names``; CdrError if the names differ."""
    layout = _joint_layout(tuple(names))
    if layout.matches(data):  # the layout holds the names: they match
        return layout.stamp_ns(data), layout.slot_array(data, 0)
    msg = joint_state_from_cdr(data)
    if msg.names != list(names):
        raise CdrError(f'activations: names {msg.names} differ from the model\'s {list(names)}')
    return msg.t_ns, msg.position


def muscles_cdr(record: StepRecord, line_names: Sequence[str], t_ns: int) -> bytes:
    """``/jaw/muscles``: position = length (m), velocity = lengthening rate (m/s), effort = tension (N)."""
    return _joint_message(tuple(line_names), ()).pack(t_ns, record.muscle_length_m, record.muscle_rate_m_s,
                                                      record.muscle_tension_N)


def constraints_cdr(record: StepRecord, constraint_names: Sequence[str], t_ns: int) -> bytes:
    """``/jaw/constraint_forces``: effort = force (N, compression > 0), position = violation (m); velocity NaN."""
    return _joint_message(tuple(constraint_names), (1,)).pack(t_ns, record.constraint_violation_m,
                                                              record.constraint_force_N)
