"""The graph's QoS profiles, their rosbag2 metadata form, and ``builtin_interfaces/Time`` stamps.

Every graph publisher is reliable and transient local; readers are transient local in lock-step
(no start-up loss) and volatile in real time, so any source (a motion-capture driver) can feed
them.
"""
from __future__ import annotations

from typing import Any

from builtin_interfaces.msg import Time
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

#: History kept by every graph publisher for late-joining transient-local readers (lock-step
#: start-up: a reader that matches after the first messages still gets them).
HISTORY_DEPTH = 100
#: Publishers: reliable, transient local.
PUBLISHER_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=HISTORY_DEPTH,
                           reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: Marker publishers keep less history (messages of ~100 kB).
MARKER_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)


def subscriber_qos(lock_step: bool, depth: int = HISTORY_DEPTH) -> QoSProfile:
    """Reader QoS: transient local in lock-step (no start-up loss), volatile in real time (any source)."""
    durability = DurabilityPolicy.TRANSIENT_LOCAL if lock_step else DurabilityPolicy.VOLATILE
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                      durability=durability)


def time_msg(t_ns: int) -> Time:
    """builtin_interfaces/Time of ``t_ns``."""
    return Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)


_INFINITE_NS = 9223372036854775807


def _duration_yaml(d: Duration) -> dict[str, int]:
    ns = d.nanoseconds
    if ns <= 0 or ns >= _INFINITE_NS:
        return {'sec': 9223372036, 'nsec': 854775807}
    return {'sec': ns // 1_000_000_000, 'nsec': ns % 1_000_000_000}


def qos_profile_dict(qos: QoSProfile) -> dict[str, Any]:
    """rosbag2 (metadata version 9) form of one offered QoS profile."""
    def name(policy: Any) -> str:
        return policy.name.lower() if policy.name not in ('UNKNOWN', 'SYSTEM_DEFAULT') else 'unknown'
    history = name(qos.history)
    return {
        'history': history, 'depth': int(qos.depth) if history != 'unknown' else 0,
        'reliability': name(qos.reliability), 'durability': name(qos.durability),
        'deadline': _duration_yaml(qos.deadline), 'lifespan': _duration_yaml(qos.lifespan),
        'liveliness': name(qos.liveliness),
        'liveliness_lease_duration': _duration_yaml(qos.liveliness_lease_duration),
        'avoid_ros_namespace_conventions': bool(qos.avoid_ros_namespace_conventions),
    }
