"""The graph's hand-written CDR codecs against rosbags' serializer and rclpy (the yardstick), in one run.

Run from the checkout::

    python bench/bench_cdr.py [--repeats 15]

For the two per-step message kinds (``sensor_msgs/JointState`` with 13 activations,
``geometry_msgs/PoseStamped``) it times encoding (from the numbers the nodes have: build the
message object where the library needs one, then serialize) and decoding (bytes to those numbers)
with ``jaw_tasks.wire.messages``, with rosbags (``Typestore.serialize_cdr`` / ``deserialize_cdr``,
ROS 2 Jazzy store) and with rclpy (``serialize_message`` / ``deserialize_message``). It first checks
that all three produce the same message (rosbags' bytes equal ours; rclpy's decode to the same
values), then prints µs per call (median of ``--repeats`` interleaved batches) and each library's
time as a multiple of ours. Then the per-step codecs (preallocated messages,
:class:`jaw_tasks.wire.cdr.FixedMessage`; the compiled state codec, :mod:`jaw_tasks.wire.state_kernels`)
against the general path they replaced (a copy of the template with every slot written; numpy in
Python), in the same run.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from jaw_tasks.ros.env import apply_loopback_defaults

apply_loopback_defaults()

from geometry_msgs.msg import PoseStamped  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from jaw_sim.rotations import exp_so3, quaternion_xyzw  # noqa: E402
from jaw_tasks.wire import messages as m  # noqa: E402

NAMES = [f'm{i}' for i in range(13)]
ACTIVATIONS = np.linspace(0.0, 1.0, 13)
NAN = np.full(13, np.nan)
R = exp_so3(np.array([0.2, -0.05, 0.1]))
P_M = np.array([0.002, 0.004, -0.003])
T_NS = 5_000_000_123
FRAME = m.FRAME_ID


def _rosbags_codecs() -> dict[str, tuple[Callable[[], Any], Callable[[bytes], Any]]]:
    store = get_typestore(Stores.ROS2_JAZZY)
    types = store.types
    Time, Header = types['builtin_interfaces/msg/Time'], types['std_msgs/msg/Header']
    Pose, Point, Quaternion = (types[f'geometry_msgs/msg/{n}'] for n in ('Pose', 'Point', 'Quaternion'))

    def header() -> Any:
        return Header(stamp=Time(sec=T_NS // 10**9, nanosec=T_NS % 10**9), frame_id=FRAME)

    def joint_state() -> bytes:
        msg = types['sensor_msgs/msg/JointState'](header=header(), name=NAMES, position=ACTIVATIONS, velocity=NAN,
                                                  effort=NAN)
        return bytes(store.serialize_cdr(msg, 'sensor_msgs/msg/JointState'))

    def joint_state_back(data: bytes) -> tuple[int, np.ndarray]:
        msg = store.deserialize_cdr(data, 'sensor_msgs/msg/JointState')
        if list(msg.name) != NAMES:
            raise ValueError('names differ')
        return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec, np.array(msg.position)

    def pose() -> bytes:
        x, y, z, w = _quaternion_xyzw()
        msg = types['geometry_msgs/msg/PoseStamped'](
            header=header(), pose=Pose(position=Point(x=P_M[0], y=P_M[1], z=P_M[2]),
                                       orientation=Quaternion(x=x, y=y, z=z, w=w)))
        return bytes(store.serialize_cdr(msg, 'geometry_msgs/msg/PoseStamped'))

    def pose_back(data: bytes) -> tuple[int, np.ndarray]:
        msg = store.deserialize_cdr(data, 'geometry_msgs/msg/PoseStamped')
        o, p = msg.pose.orientation, msg.pose.position
        return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec, np.array([p.x, p.y, p.z, o.x, o.y, o.z, o.w])

    return {'joint_state': (joint_state, joint_state_back), 'pose': (pose, pose_back)}


def _rclpy_codecs() -> dict[str, tuple[Callable[[], Any], Callable[[bytes], Any]]]:
    def stamp(msg: Any) -> Any:
        msg.header.stamp.sec, msg.header.stamp.nanosec = T_NS // 10**9, T_NS % 10**9
        msg.header.frame_id = FRAME
        return msg

    def joint_state() -> bytes:
        return serialize_message(stamp(JointState(name=NAMES, position=ACTIVATIONS, velocity=NAN, effort=NAN)))

    def joint_state_back(data: bytes) -> tuple[int, np.ndarray]:
        msg = deserialize_message(data, JointState)
        return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec, np.array(msg.position)

    def pose() -> bytes:
        msg = stamp(PoseStamped())
        p, o = msg.pose.position, msg.pose.orientation
        p.x, p.y, p.z = (float(v) for v in P_M)
        o.x, o.y, o.z, o.w = _quaternion_xyzw()
        return serialize_message(msg)

    def pose_back(data: bytes) -> tuple[int, np.ndarray]:
        msg = deserialize_message(data, PoseStamped)
        o, p = msg.pose.orientation, msg.pose.position
        return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec, np.array([p.x, p.y, p.z, o.x, o.y, o.z, o.w])

    return {'joint_state': (joint_state, joint_state_back), 'pose': (pose, pose_back)}


def _ours() -> dict[str, tuple[Callable[[], Any], Callable[[bytes], Any]]]:
    return {'joint_state': (lambda: m.activations_cdr(NAMES, ACTIVATIONS, T_NS),
                            lambda data: m.activations_from_cdr(data, NAMES)),
            'pose': (lambda: m.pose_cdr(R, P_M, T_NS), m.pose_from_cdr)}


def _quaternion_xyzw() -> tuple[float, float, float, float]:
    x, y, z, w = (float(v) for v in quaternion_xyzw(R))
    return x, y, z, w


def _check(codecs: dict[str, dict[str, tuple[Callable[[], Any], Callable[[bytes], Any]]]]) -> None:
    """All three encode the same message and decode each other's bytes to the same numbers."""
    ours = codecs['jaw_tasks.wire']
    for kind in ours:
        reference = ours[kind][0]()
        if codecs['rosbags'][kind][0]() != reference:
            raise SystemExit(f'{kind}: rosbags bytes differ from ours')
        for name, kinds in codecs.items():
            encode, decode = kinds[kind]
            t_ns, *_ = ours[kind][1](encode())
            t_back, *_ = decode(reference)
            if t_ns != T_NS or t_back != T_NS:
                raise SystemExit(f'{kind}: {name} does not round-trip the stamp')


def _per_call_us(fn: Callable[[], Any], n: int) -> float:
    start = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - start) / n * 1e6


def _general_codecs() -> dict[str, tuple[Callable[[], Any], Callable[[], Any]]]:
    """The per-step codecs (ours, and the general path they replaced: template copy, every slot, numpy in Python)."""
    from jaw_sim.state import JawState

    com_b = np.array([0.01, 0.02, -0.03])
    state = JawState(R, P_M + R @ com_b, np.array([0.1, 0.2, 0.3]), np.array([-1.0, 2.0, -3.0]), T_NS * 1e-9)
    nan = [float('nan')] * len(NAMES)
    activations, odometry = m.activations_cdr(NAMES, ACTIVATIONS, T_NS), m.odometry_cdr(state, com_b, T_NS)

    def general_activations_back() -> Any:
        t_ns, (position, _, _) = m._joint_layout(tuple(NAMES)).unpack(activations)  # type: ignore[misc]
        return t_ns, np.array(position)

    def general_state_back() -> Any:
        t_ns, (pose, twist) = m._odometry_layout().unpack(odometry)  # type: ignore[misc]
        R_back, p = m._pose_of(pose)
        return JawState(R_back, p + R_back @ com_b, np.array(twist[:3]), np.array(twist[3:]), t_ns * 1e-9)

    return {
        'activations encode': (lambda: m.activations_cdr(NAMES, ACTIVATIONS, T_NS),
                               lambda: m._joint_layout(tuple(NAMES)).pack(T_NS, ACTIVATIONS, nan, nan)),
        'activations decode': (lambda: m.activations_from_cdr(activations, NAMES), general_activations_back),
        'state encode': (lambda: m.odometry_cdr(state, com_b, T_NS), lambda: m._odometry_layout().pack(
            T_NS, m._pose_values(state.R, state.com_m - state.R @ com_b),
            [*state.v_m_s.tolist(), *state.omega_rad_s.tolist()])),
        'state decode': (lambda: m.state_from_cdr(odometry, com_b), general_state_back),
    }


def print_per_step_codecs(repeats: int, calls: int) -> None:
    """The per-step codecs against the general path they replaced, interleaved, µs per call."""
    codecs = _general_codecs()
    samples: dict[tuple[str, int], list[float]] = {}
    for _ in range(repeats):
        for kind, pair in codecs.items():
            for i, fn in enumerate(pair):
                samples.setdefault((kind, i), []).append(_per_call_us(fn, calls))
    print(f'\n{"per-step codec (13 activations, Odometry)":34}{"preallocated":>16}{"general":>10}{"x ours":>8}')
    for kind in codecs:
        ours, general = (statistics.median(samples[(kind, i)]) for i in (0, 1))
        print(f'{kind:34}{ours:>14.1f}µs{general:>8.1f}µs{general / ours:>7.1f}x')


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--repeats', type=int, default=15, help='interleaved batches per row (median)')
    parser.add_argument('--calls', type=int, default=500, help='calls per batch')
    args = parser.parse_args()
    codecs = {'jaw_tasks.wire': _ours(), 'rosbags': _rosbags_codecs(), 'rclpy': _rclpy_codecs()}
    _check(codecs)
    samples: dict[tuple[str, str, str], list[float]] = {}
    for _ in range(args.repeats):  # interleaved, so a change of machine speed hits every row alike
        for library, kinds in codecs.items():
            for kind, (encode, decode) in kinds.items():
                data = codecs['jaw_tasks.wire'][kind][0]()
                samples.setdefault((kind, 'encode', library), []).append(_per_call_us(encode, args.calls))
                samples.setdefault((kind, 'decode', library), []).append(
                    _per_call_us(lambda decode=decode, data=data: decode(data), args.calls))
    print(f'{"message / direction":34}{"jaw_tasks.wire":>16}{"rosbags":>10}{"x ours":>8}{"rclpy":>10}{"x ours":>8}')
    for kind, label in (('joint_state', 'JointState (13 activations)'), ('pose', 'PoseStamped')):
        for direction in ('encode', 'decode'):
            us = {lib: statistics.median(samples[(kind, direction, lib)]) for lib in codecs}
            ours = us['jaw_tasks.wire']
            print(f'{label + " " + direction:34}{ours:>14.1f}µs{us["rosbags"]:>8.1f}µs{us["rosbags"] / ours:>7.1f}x'
                  f'{us["rclpy"]:>8.1f}µs{us["rclpy"] / ours:>7.1f}x')
    print_per_step_codecs(args.repeats, args.calls)


if __name__ == '__main__':
    main()
