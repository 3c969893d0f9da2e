"""ROS 2 node ``recorder``: records every topic of the graph to a rosbag2-layout MCAP bag.

Subscriptions are raw (``raw=True``): the bytes written are exactly those received (never
re-serialized, see README: rclpy's ``serialize_message`` pads). The graph's topics are subscribed at
start (transient local in lock-step, so nothing published before matching is lost); any other topic
that appears (``/rosout``, ``/parameter_events``, a motion-capture stream) is added within
``discovery_period_s`` with QoS adapted to its publishers, as rosbag2 does.

The subscriptions are not dispatched one message at a time (:class:`jaw_tasks.ros.polled.PolledReaders`):
a timer of the recorder takes what they hold every ``poll_period_s`` (at most ``RECORDER_DEPTH``
messages per topic may wait), then writes them in order of arrival. Per message: ``log_time`` =
the middleware's receive time (ns since the epoch); ``publish_time`` = the message's header stamp
(sim time, read from the CDR bytes) or, for types without a leading stamp, the sim time at the
take; channels carry the publishers' QoS (``offered_qos_profiles``) and the type hash.

The bag is written by a child process (:class:`jaw_tasks.bag.writer_process.BagWriterProcess`): the
poll only queues the bytes, and every ``batch_messages`` messages or ``batch_interval_s`` of wall
time the queue goes to the child, which encodes and writes it on another CPU. In one process with
the other nodes this takes the MCAP encoding off their thread (Python runs one thread at a time).

Crash guarantee: a recorder killed even by SIGKILL loses only its unsent batch (fewer than
``batch_messages`` messages, received within ``batch_interval_s``); its writer process then writes
what it has and closes the bag (``metadata.yaml``). If the writer process is killed as well, the
bag is readable up to its last complete chunk (:class:`jaw_tasks.bag.writer.BagWriter`: a chunk is handed
to the operating system at least every ``flush_every_messages`` messages and every
``flush_interval_s`` of receive time; ``read_bag(..., allow_truncated=True)``). On SIGINT/SIGTERM
the recorder drains its queues and closes the bag.
"""
from __future__ import annotations

import time
from typing import Any

import yaml
from rclpy.clock import Clock, ClockType
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from jaw_tasks.bag.writer_process import BagWriterProcess
from jaw_tasks.core.errors import RecorderError
from jaw_tasks.ros.env import run_node
from jaw_tasks.ros.message_types import message_class
from jaw_tasks.ros.node_settings import RecorderSettings
from jaw_tasks.ros.nodes.base import GraphNodeBase
from jaw_tasks.ros.qos import PUBLISHER_QOS, qos_profile_dict, subscriber_qos
from jaw_tasks.wire import messages as m

#: Reader queue depth: the recorder may fall this far behind a topic without losing messages.
RECORDER_DEPTH = 1000


class RecorderNode(GraphNodeBase):
    """Writes every received message to one bag (see the module doc)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('recorder', **kwargs)
        s = self.declare_settings(RecorderSettings)
        self.lock_step, self.discovery_period_s = s.lock_step, s.discovery_period_s
        if not s.bag_path:
            raise RecorderError('bag_path: required (a bag folder that does not exist yet)')
        self.writer = BagWriterProcess(s.bag_path, batch_messages=s.batch_messages, batch_interval_s=s.batch_interval_s,
                                       compression=s.compression, flush_every_messages=s.flush_every_messages,
                                       flush_interval_ns=round(s.flush_interval_s * 1e9))
        self.writer.open()
        self.received: dict[str, int] = {}
        self._types: dict[str, str] = {}
        self._channels: set[str] = set()
        for topic, type_name in m.GRAPH_TOPICS.items():
            self._subscribe(topic, type_name, subscriber_qos(self.lock_step, RECORDER_DEPTH))
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(s.poll_period_s, self.on_poll, clock=steady)
        if self.discovery_period_s > 0:
            self.create_timer(self.discovery_period_s, self.on_discovery, clock=steady)

    def _subscribe(self, topic: str, type_name: str, qos: QoSProfile) -> None:
        self._types[topic] = type_name
        self.received[topic] = 0
        self.readers.subscribe(topic, message_class(type_name), qos)

    def on_poll(self) -> None:
        """Write what the subscriptions hold; send the writer's batch if it is due."""
        self._poll()
        if self.error is None:
            try:
                self.writer.send_if_due()
            except RecorderError as err:
                self.fail(f'writing the bag: {err}')

    def _poll(self) -> int:
        """Take every message the subscriptions hold and write them in order of arrival; return how many.

        Publish time: the header stamp, or for types without one the sim time of this poll.
        """
        taken = self.readers.take_all()
        if not taken or self.error is not None:
            return len(taken)
        now_ns: int | None = None  # sim time of the poll, read only for a message without a stamp
        types, received, messages = self._types, self.received, []
        try:
            for received_ns, topic, data in taken:
                if topic not in self._channels:
                    self._add_channel(topic)
                stamp = m.cdr_stamp_ns(types[topic], data)
                if stamp is None:
                    stamp = now_ns = self.get_clock().now().nanoseconds if now_ns is None else now_ns
                messages.append((topic, data, received_ns, stamp))
                received[topic] += 1
            self.writer.write_many(messages)
        except RecorderError as err:
            self.fail(f'recording: {err}')
        return len(taken)

    def on_discovery(self) -> None:
        """Subscribe to topics that appeared, with QoS compatible with all their publishers."""
        for topic, types in self.get_topic_names_and_types():
            if topic in self._types or len(types) != 1:
                continue
            infos = self.get_publishers_info_by_topic(topic)
            if not infos:
                continue
            reliable = all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
            latched = all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
            qos = QoSProfile(depth=RECORDER_DEPTH,
                             reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
            try:
                self._subscribe(topic, types[0], qos)
            except RecorderError as err:
                self.get_logger().warning(f'not recording {topic}: {err}')

    def _add_channel(self, topic: str) -> None:
        """Register the channel with the QoS its publishers offer (known once data arrives)."""
        infos = self.get_publishers_info_by_topic(topic)
        profiles = [qos_profile_dict(i.qos_profile) for i in infos] or [qos_profile_dict(PUBLISHER_QOS)]
        self.writer.add_topic(topic, self._types[topic], yaml.safe_dump(profiles, sort_keys=False))
        self._channels.add(topic)

    def drain(self, quiet_s: float = 0.2, timeout_s: float = 10.0) -> None:
        """Take messages until none has arrived for ``quiet_s`` (wall clock), at most ``timeout_s``."""
        end = time.monotonic() + timeout_s
        quiet_since = time.monotonic()
        while time.monotonic() < end:
            if self._poll():
                quiet_since = time.monotonic()
            elif time.monotonic() - quiet_since > quiet_s:
                return
            time.sleep(0.01)

    def finish(self) -> None:
        """Drain the queues, then close the bag (summary, metadata record, metadata.yaml); failures set ``error``."""
        self.drain()
        try:
            self.writer.close()
        except RecorderError as err:
            self.fail(f'closing the bag: {err}')


def main(args: list[str] | None = None) -> int:
    """``ros2 run jaw_lab recorder --ros-args -p bag_path:=out/run [--params-file config/recorder.yaml]``."""
    return run_node(RecorderNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
