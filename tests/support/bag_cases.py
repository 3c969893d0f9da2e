"""Messages of every recorded type and a written bag, shared by the bag writer and reader tests."""
from __future__ import annotations

from pathlib import Path
from typing import Any, NamedTuple

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point, PoseStamped
from mcap.records import Chunk, Message
from mcap.stream_reader import StreamReader, breakup_chunk
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from jaw_tasks.bag.writer import BagWriter

MS = 1_000_000


def joint_state(i: int) -> JointState:
    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(i * 5 * MS, 10**9)
    msg.header.frame_id = 'jaw'
    msg.name = [f'muscle_{k:02d}' for k in range(24)]
    msg.position = [0.125 * (i + k) for k in range(24)]
    msg.velocity = [-0.25 * k for k in range(24)]
    msg.effort = [float(i % 7) * k for k in range(24)]
    return msg


def odometry(i: int) -> Odometry:
    msg = Odometry()
    msg.header.frame_id, msg.child_frame_id = 'skull', 'mandible'
    msg.pose.pose.position.x = 0.001 * i
    msg.pose.pose.orientation.w = 1.0
    msg.pose.covariance = [0.5 * k for k in range(36)]
    msg.twist.twist.angular.z = -0.75 * i
    return msg


def clock(i: int) -> Clock:
    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = divmod(i * 5 * MS, 10**9)
    return msg


def diagnostics(i: int) -> DiagnosticArray:
    status = DiagnosticStatus(level=DiagnosticStatus.WARN if i % 2 else DiagnosticStatus.OK,
                              name='jaw_sim', message=f'step {i}', hardware_id='sim')
    status.values = [KeyValue(key='qp_iterations', value=str(10 + i)),
                     KeyValue(key='residual', value='1e-9')]
    return DiagnosticArray(status=[status])


def markers(i: int) -> MarkerArray:
    mesh = Marker(ns='jaw', id=1, type=Marker.TRIANGLE_LIST, action=Marker.ADD)
    mesh.header.frame_id = 'skull'
    mesh.scale.x = mesh.scale.y = mesh.scale.z = 1.0
    mesh.color = ColorRGBA(r=0.5, g=0.25, b=0.125, a=1.0)
    mesh.points = [Point(x=0.5 * k, y=float(i), z=-0.25 * k) for k in range(9)]
    lines = Marker(ns='muscles', id=2, type=Marker.LINE_LIST)
    lines.points = [Point(x=float(k)) for k in range(4)]
    lines.colors = [ColorRGBA(r=1.0, a=1.0), ColorRGBA(g=1.0, a=0.5)] * 2
    return MarkerArray(markers=[mesh, lines])


def target_pose(i: int) -> PoseStamped:
    msg = PoseStamped()
    msg.header.frame_id = 'skull'
    msg.pose.position.z = -0.0625 * i
    msg.pose.orientation.w = 1.0
    return msg


# topic: (type, factory, period in ms, count)
TOPICS = {
    '/joint_states': ('sensor_msgs/msg/JointState', joint_state, 5, 120),
    '/jaw/odom': ('nav_msgs/msg/Odometry', odometry, 5, 120),
    '/clock': ('rosgraph_msgs/msg/Clock', clock, 5, 120),
    '/diagnostics': ('diagnostic_msgs/msg/DiagnosticArray', diagnostics, 100, 6),
    '/jaw/markers': ('visualization_msgs/msg/MarkerArray', markers, 200, 3),
    '/jaw/target_pose': ('geometry_msgs/msg/PoseStamped', target_pose, 20, 30),
}


class Sent(NamedTuple):
    log_time_ns: int
    publish_time_ns: int
    data: bytes
    msg: Any


class WrittenBag(NamedTuple):
    folder: Path
    sent: dict[str, list[Sent]]
    order: list[str]
    """Topic of each message, in the order written."""

    @property
    def mcap_path(self) -> Path:
        return self.folder / f'{self.folder.name}_0.mcap'


@pytest.fixture(scope='session')
def written(tmp_path_factory: pytest.TempPathFactory) -> WrittenBag:
    folder = tmp_path_factory.mktemp('bags') / 'run'
    schedule = sorted((i * period * MS, topic, i)
                      for topic, (_, _, period, count) in TOPICS.items() for i in range(count))
    sent: dict[str, list[Sent]] = {topic: [] for topic in TOPICS}
    order = [topic for _, topic, _ in schedule]
    with BagWriter(folder, flush_every_messages=100) as writer:
        for topic, (type_name, _, _, _) in TOPICS.items():
            writer.add_topic(topic, type_name)
        for log_time_ns, topic, i in schedule:
            msg = TOPICS[topic][1](i)
            data = serialize_message(msg)
            writer.write(topic, data, log_time_ns + 1000, publish_time_ns=log_time_ns)
            sent[topic].append(Sent(log_time_ns + 1000, log_time_ns, data, msg))
    return WrittenBag(folder, sent, order)


def chunk_messages(mcap_path: Path) -> list[list[int]]:
    """Log times of the messages of each chunk, read with mcap's own stream reader."""
    with mcap_path.open('rb') as stream:
        return [[m.log_time for m in breakup_chunk(record) if isinstance(m, Message)]
                for record in StreamReader(stream, emit_chunks=True).records
                if isinstance(record, Chunk)]
