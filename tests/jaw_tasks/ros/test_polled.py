"""jaw_tasks.ros.polled: polled readers take every message in arrival order."""
from __future__ import annotations

import time

import pytest

from jaw_tasks.wire import messages as m


@pytest.mark.ros
def test_polled_readers_take_everything_in_arrival_order() -> None:
    """PolledReaders: messages wait in the middleware until taken; take_all merges topics by receive time."""
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node
    from rclpy.qos import QoSProfile
    from sensor_msgs.msg import JointState

    from jaw_tasks.ros.polled import PolledReaders

    context = Context()
    rclpy.init(context=context)
    try:
        owner, source = Node('owner', context=context), Node('source', context=context)
        readers = PolledReaders(owner)
        qos = QoSProfile(depth=50)
        for topic in ('/a', '/b'):
            readers.subscribe(topic, JointState, qos)
        pubs = {topic: source.create_publisher(JointState, topic, qos) for topic in ('/a', '/b')}
        deadline = time.monotonic() + 10
        while any(p.get_subscription_count() < 1 for p in pubs.values()) and time.monotonic() < deadline:
            time.sleep(0.01)
        sent = []
        for i in range(10):
            topic = '/a' if i % 3 else '/b'
            data = m.forces_cdr({'X': float(i)}, i)
            pubs[topic].publish(data)
            sent.append((topic, data))
        deadline = time.monotonic() + 10
        taken: list = []
        while len(taken) < 10 and time.monotonic() < deadline:  # nobody spins: the bytes wait until taken
            taken += readers.take_all()
            time.sleep(0.01)
        assert [(topic, data) for _, topic, data in taken] == sent
        assert [t for t, _, _ in taken] == sorted(t for t, _, _ in taken)
        assert abs(taken[0][0] - time.time_ns()) < 10 * 10**9  # receive times on the system clock
        assert readers.take_all() == [] and readers.take('/a') == []
        readers.destroy()
    finally:
        rclpy.try_shutdown(context=context)
