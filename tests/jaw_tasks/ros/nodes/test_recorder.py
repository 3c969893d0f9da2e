"""The recorder node: every published message is in the bag, and the bag reads back with rosbags and mcap-ros2."""
from __future__ import annotations

from collections import Counter

import pytest
import yaml

from jaw_tasks.wire import messages as m


@pytest.mark.ros
@pytest.mark.parametrize('which', ['one_process', pytest.param('processes', marks=pytest.mark.slow)])
def test_every_published_message_is_in_the_bag(which: str, request: pytest.FixtureRequest) -> None:
    run = request.getfixturevalue(which)
    assert set(run.published) == set(m.GRAPH_TOPICS) - {m.MOCAP_DIAGNOSTICS}  # a task's graph: no mocap_source
    for topic, count in run.published.items():
        assert run.recorded.get(topic, 0) == count, topic
    assert run.published[m.STATE] == run.published[m.ACTIVATIONS] == 100
    assert run.published[m.TARGET_POSE] == 101
    assert run.published[m.TARGET_FORCES] == 0  # no bite plane: no force target is streamed or awaited


@pytest.mark.ros
def test_bag_reads_back_with_rosbags_and_mcap_ros2(one_process) -> None:
    from mcap_ros2.reader import read_ros2_messages
    from rosbags.highlevel import AnyReader

    with AnyReader([one_process.bag_path]) as reader:
        counts = Counter()
        for connection, _, raw in reader.messages():
            reader.deserialize(raw, connection.msgtype)
            counts[connection.topic] += 1
    assert dict(counts) == one_process.recorded
    stamps = []
    counts = Counter()
    for msg in read_ros2_messages(str(one_process.bag_path / 'bag_0.mcap')):
        counts[msg.channel.topic] += 1
        if msg.channel.topic == m.STATE:
            stamps.append(msg.ros_msg.header.stamp.sec * 10**9 + msg.ros_msg.header.stamp.nanosec)
            assert msg.publish_time_ns == stamps[-1]
    assert dict(counts) == one_process.recorded
    assert stamps == [i * 1_000_000 for i in range(100)]
    metadata = yaml.safe_load((one_process.bag_path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert metadata['message_count'] == sum(one_process.recorded.values())
    qos = {t['topic_metadata']['name']: t['topic_metadata']['offered_qos_profiles']
           for t in metadata['topics_with_message_count']}
    assert qos[m.STATE][0]['durability'] == 'transient_local'
    assert len(qos[m.MARKERS]) == 2  # the dynamic and the static (latched skull) publisher
