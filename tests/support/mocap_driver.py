"""A stand-in tracker driver (run as its own process by the live-driver test).

Publishes ``geometry_msgs/PoseStamped`` of a splint rigid body in the tracker frame on ``--topic``, as
an optical tracker's ROS 2 driver would: frames at ``--rate-hz`` with uniform jitter, a fraction
dropped, each stamped with its capture time (system clock) and published ``--latency-s`` later.
The jaw rests until the simulation's ``/clock`` passes 0 (the session starts), then moves REST -> OPEN
-> REST over 1 s (tests/support/mocap_streams.true_pose), repeated.
"""
from __future__ import annotations

import argparse
import signal
import sys
import time
from collections import deque
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the checkout: tests/ is a package

from tests.support.mocap_streams import true_pose


def _transform(values):
    from jaw_sim.rotations import matrix_from_quaternion_xyzw
    return matrix_from_quaternion_xyzw(np.asarray(values[3:], dtype=float)), np.asarray(values[:3], dtype=float)


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument('--topic', default='/tracker/jaw/pose')
    parser.add_argument('--rate-hz', type=float, default=100.0)
    parser.add_argument('--jitter-s', type=float, default=0.002)
    parser.add_argument('--drop', type=float, default=0.05)
    parser.add_argument('--latency-s', type=float, default=0.02)
    parser.add_argument('--seconds', type=float, default=20.0)
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--tracker-to-skull', type=float, nargs=7, required=True)
    parser.add_argument('--splint-in-body', type=float, nargs=7, required=True)
    args = parser.parse_args()

    from jaw_tasks.ros.env import apply_loopback_defaults
    apply_loopback_defaults()
    import rclpy
    from geometry_msgs.msg import PoseStamped
    from rclpy.qos import qos_profile_sensor_data
    from rosgraph_msgs.msg import Clock

    from jaw_sim.rotations import quaternion_xyzw

    R_ts, p_ts = _transform(args.tracker_to_skull)
    R_sb, p_sb = _transform(args.splint_in_body)
    rng = np.random.default_rng(args.seed)
    from rclpy.signals import SignalHandlerOptions
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    stop: list[int] = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    node = rclpy.create_node('fake_tracker_driver')
    pub = node.create_publisher(PoseStamped, args.topic, qos_profile_sensor_data)
    moving_since: list[int] = []
    node.create_subscription(Clock, '/clock', lambda msg: moving_since or (
        msg.clock.sec + msg.clock.nanosec > 0 and moving_since.append(time.time_ns())), 10)
    while pub.get_subscription_count() < 1 and not stop:
        time.sleep(0.01)
    start = time.time_ns()
    pending: deque[tuple[int, np.ndarray, np.ndarray]] = deque()
    next_capture = start
    period_ns = round(1e9 / args.rate_hz)
    published = dropped = 0
    while time.time_ns() - start < args.seconds * 1e9 and not stop:
        rclpy.spin_once(node, timeout_sec=0)
        now = time.time_ns()
        if now >= next_capture:
            capture = now
            next_capture += period_ns + round(rng.uniform(-args.jitter_s, args.jitter_s) * 1e9)
            if rng.random() < args.drop:
                dropped += 1
            else:
                R_jaw, p_jaw = true_pose(((capture - moving_since[0]) * 1e-9) % 1.0 if moving_since else 0.0)
                R_splint = R_jaw @ R_sb  # splint in the skull frame, then in the tracker frame
                p_splint = R_jaw @ p_sb + p_jaw
                pending.append((capture, R_ts.T @ R_splint, R_ts.T @ (p_splint - p_ts)))
        while pending and now - pending[0][0] >= args.latency_s * 1e9:
            capture, R, p = pending.popleft()
            msg = PoseStamped()
            msg.header.frame_id = 'tracker'
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(capture, 10**9)
            msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = p.tolist()
            o = msg.pose.orientation
            o.x, o.y, o.z, o.w = quaternion_xyzw(R).tolist()
            pub.publish(msg)
            published += 1
        time.sleep(0.0005)
    print(f'moving after {(moving_since[0] - start) * 1e-9 if moving_since else float("nan"):.2f} s', flush=True)
    print(f'published {published} dropped {dropped}', flush=True)
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
