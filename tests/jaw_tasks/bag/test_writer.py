"""jaw_tasks.bag.writer: rosbag2 layout, metadata, zstd chunks, flush policy, a killed writer, failures."""
from __future__ import annotations

import re
import signal
import subprocess
import sys
import textwrap
import threading
from pathlib import Path

import pytest
import yaml
from ament_index_python.packages import get_package_share_directory
from mcap.reader import make_reader
from rclpy.serialization import serialize_message
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from jaw_tasks.bag.reader import read_bag
from jaw_tasks.bag.writer import DEFAULT_QOS_PROFILES_YAML, BagWriter
from jaw_tasks.core.errors import BagError, RecorderError
from jaw_tasks.ros.message_types import decode_topic
from jaw_tasks.wire.msgdefs import message_definition
from tests.support.bag_cases import (
    MS,
    TOPICS,
    WrittenBag,
    chunk_messages,
    clock,
    joint_state,
)
from tests.support.paths import checkout_env


def recoverable(writer: BagWriter) -> int:
    """Messages another reader gets from the file of a writer that is still open."""
    return read_bag(writer.mcap_path, allow_truncated=True).message_count()


CHILD = textwrap.dedent("""
    import sys, time
    from pathlib import Path
    from rclpy.serialization import serialize_message
    from jaw_tasks.bag.writer import BagWriter
    from tests.support.bag_cases import joint_state

    folder, ready_after, total = Path(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
    writer = BagWriter(folder)
    writer.open()
    writer.add_topic('/joint_states', 'sensor_msgs/msg/JointState')
    for i in range(total):
        writer.write('/joint_states', serialize_message(joint_state(i)), i * 1_000_000)
        if i + 1 == ready_after:
            print(f'READY {i + 1}', flush=True)
        if i + 1 >= ready_after:
            time.sleep(0.002)
    time.sleep(60)
""")


def test_schema_text_has_rosbag2_layout() -> None:
    definition = message_definition('geometry_msgs/msg/PoseStamped')
    sections = definition.text.split('\n' + '=' * 80 + '\n')
    share = Path(get_package_share_directory('geometry_msgs'))
    assert sections[0] == (share / 'msg' / 'PoseStamped.msg').read_text()
    names = [s.split('\n', 1)[0] for s in sections[1:]]
    assert names == ['MSG: geometry_msgs/Pose', 'MSG: geometry_msgs/Point',
                     'MSG: geometry_msgs/Quaternion', 'MSG: std_msgs/Header',
                     'MSG: builtin_interfaces/Time']
    time_msg = Path(get_package_share_directory('builtin_interfaces')) / 'msg' / 'Time.msg'
    assert sections[-1] == 'MSG: builtin_interfaces/Time\n' + time_msg.read_text()
    assert definition.encoding == 'ros2msg'
    assert re.fullmatch(r'RIHS01_[0-9a-f]{64}', definition.type_hash)
    assert message_definition('geometry_msgs/msg/PoseStamped') is definition  # cached


@pytest.mark.parametrize('type_name', sorted({spec[0] for spec in TOPICS.values()}))
def test_schema_text_parses_to_the_hashed_type(type_name: str) -> None:
    definition = message_definition(type_name)
    typestore = get_typestore(Stores.EMPTY)
    typestore.register(get_types_from_msg(definition.text, type_name))
    assert typestore.hash_rihs01(type_name) == definition.type_hash
    jazzy = get_typestore(Stores.ROS2_JAZZY)
    assert typestore.fielddefs[type_name] == jazzy.fielddefs[type_name]


def test_metadata_yaml_and_mcap_records(written: WrittenBag) -> None:
    text = (written.folder / 'metadata.yaml').read_text()
    info = yaml.safe_load(text)['rosbag2_bagfile_information']
    all_sent = [s for sent in written.sent.values() for s in sent]
    start = min(s.log_time_ns for s in all_sent)
    assert info['version'] == 9
    assert info['storage_identifier'] == 'mcap'
    assert info['ros_distro'] == 'jazzy'
    assert info['compression_format'] == ''
    assert info['message_count'] == len(all_sent)
    assert info['starting_time'] == {'nanoseconds_since_epoch': start}
    assert info['duration'] == {'nanoseconds': max(s.log_time_ns for s in all_sent) - start}
    assert info['relative_file_paths'] == ['run_0.mcap']
    assert info['files'][0]['path'] == 'run_0.mcap'
    assert info['files'][0]['message_count'] == len(all_sent)
    by_topic = {t['topic_metadata']['name']: t for t in info['topics_with_message_count']}
    assert {k: v['message_count'] for k, v in by_topic.items()} == {
        topic: len(sent) for topic, sent in written.sent.items()}
    for topic, (type_name, *_) in TOPICS.items():
        meta = by_topic[topic]['topic_metadata']
        assert meta['type'] == type_name
        assert meta['serialization_format'] == 'cdr'
        assert meta['type_description_hash'] == message_definition(type_name).type_hash
        assert meta['offered_qos_profiles'] == yaml.safe_load(DEFAULT_QOS_PROFILES_YAML)

    with written.mcap_path.open('rb') as stream:
        reader = make_reader(stream)
        assert reader.get_header().profile == 'ros2'
        summary = reader.get_summary()
        records = list(reader.iter_metadata())
    assert summary is not None
    assert [(r.name, list(r.metadata)) for r in records] == [('rosbag2', ['serialized_metadata'])]
    assert yaml.safe_load(records[0].metadata['serialized_metadata']) == info
    assert read_bag(written.folder).serialized_metadata == records[0].metadata[
        'serialized_metadata']
    assert sorted(s.name for s in summary.schemas.values()) == sorted(
        {spec[0] for spec in TOPICS.values()})
    for schema in summary.schemas.values():
        assert schema.encoding == 'ros2msg'
        assert schema.data.decode() == message_definition(schema.name).text
    for channel in summary.channels.values():
        assert channel.message_encoding == 'cdr'
        assert channel.metadata == {
            'offered_qos_profiles': DEFAULT_QOS_PROFILES_YAML,
            'topic_type_hash': message_definition(TOPICS[channel.topic][0]).type_hash}


def test_chunks_are_zstd_compressed(written: WrittenBag) -> None:
    with written.mcap_path.open('rb') as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None
    assert len(summary.chunk_indexes) > 1
    assert {c.compression for c in summary.chunk_indexes} == {'zstd'}
    assert all(c.compressed_size < c.uncompressed_size for c in summary.chunk_indexes)


def test_flush_policy_closes_chunks(tmp_path: Path) -> None:
    data = serialize_message(joint_state(0))
    with BagWriter(tmp_path / 'count', compression='none', flush_every_messages=10,
                   flush_interval_ns=10**12) as writer:
        writer.add_topic('/joint_states', 'sensor_msgs/msg/JointState')
        for i in range(35):
            writer.write('/joint_states', data, i)
        assert recoverable(writer) == 30
    assert [len(c) for c in chunk_messages(writer.mcap_path)] == [10, 10, 10, 5]

    with BagWriter(tmp_path / 'time', flush_interval_ns=100 * MS) as writer:
        writer.add_topic('/joint_states', 'sensor_msgs/msg/JointState')
        for i in range(100):
            writer.write('/joint_states', data, i * 7 * MS)
        assert recoverable(writer) == 96
    chunks = chunk_messages(writer.mcap_path)
    assert all(c[-1] - c[0] < 100 * MS + 7 * MS for c in chunks)
    assert [len(c) for c in chunks] == [16] * 6 + [4]  # 0, 7, ..., 105 ms

    with BagWriter(tmp_path / 'size', chunk_size=10_000, flush_interval_ns=10**12) as writer:
        writer.add_topic('/joint_states', 'sensor_msgs/msg/JointState')
        for i in range(100):
            writer.write('/joint_states', data, i)
        assert recoverable(writer) >= 90
    sizes = [len(c) for c in chunk_messages(writer.mcap_path)]
    assert sizes[1:-1] == [10] * (len(sizes) - 2)  # ~1 kB messages, 10 kB chunks
    assert sum(sizes) == 100


def test_open_writer_leaves_a_readable_prefix(tmp_path: Path) -> None:
    writer = BagWriter(tmp_path / 'live')
    writer.open()
    writer.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
    for i in range(5):
        writer.write('/clock', serialize_message(clock(i)), i * MS)
    early = read_bag(tmp_path / 'live', allow_truncated=True)  # header only so far
    assert early.truncated
    assert early.message_count() == 0
    writer.flush(fsync=True)
    assert recoverable(writer) == 5
    writer.close()
    assert read_bag(tmp_path / 'live').message_count('/clock') == 5


def test_killed_writer_leaves_readable_prefix(tmp_path: Path) -> None:
    ready_after, total = 3000, 5000
    folder = tmp_path / 'killed'
    script = tmp_path / 'child.py'
    script.write_text(CHILD)
    proc = subprocess.Popen([sys.executable, str(script), str(folder), str(ready_after),
                             str(total)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=checkout_env())
    watchdog = threading.Timer(120, proc.kill)
    watchdog.start()
    try:
        line = proc.stdout.readline() if proc.stdout else ''
        proc.send_signal(signal.SIGKILL)
        _, stderr = proc.communicate()
    finally:
        watchdog.cancel()
    assert line.strip() == f'READY {ready_after}', stderr
    assert proc.returncode == -signal.SIGKILL
    mcap_path = folder / 'killed_0.mcap'
    assert not (folder / 'metadata.yaml').exists()

    with pytest.raises(BagError, match=re.escape(str(mcap_path)) + '.*truncated'):
        read_bag(folder)
    bag = read_bag(folder, allow_truncated=True)
    assert bag.truncated
    assert bag.problem is not None
    assert 'last complete chunk at t=' in bag.problem
    records = bag.records['/joint_states']
    # Documented bound (defaults): at most 999 messages and less than 0.5 s lost.
    assert len(records) >= ready_after - 999
    assert len(records) >= ready_after - 501  # 1 ms apart: a chunk spans 0.5 s
    assert len(records) < total
    assert [r.sequence for r in records] == list(range(1, len(records) + 1))
    assert [r.log_time_ns for r in records] == [i * MS for i in range(len(records))]
    # rclpy leaves CDR alignment padding uninitialised, so bytes differ between
    # processes; compare decoded values.
    assert decode_topic(bag, '/joint_states') == [joint_state(i) for i in range(len(records))]


def test_existing_folder_is_refused(tmp_path: Path) -> None:
    existing = tmp_path / 'existing'
    existing.mkdir()
    with pytest.raises(RecorderError, match=re.escape(f'{existing} exists already')):
        BagWriter(existing)
    late = BagWriter(tmp_path / 'late')
    (tmp_path / 'late').mkdir()
    with pytest.raises(RecorderError, match='late exists already'):
        late.open()


def test_failure_cases(tmp_path: Path) -> None:
    data = serialize_message(clock(1))
    writer = BagWriter(tmp_path / 'bag')
    with pytest.raises(RecorderError, match='is not open'):
        writer.write('/clock', data, 0)
    with pytest.raises(RecorderError, match='is not open'):
        writer.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
    with pytest.raises(RecorderError, match='is not open'):
        writer.close()
    writer.open()
    with pytest.raises(RecorderError, match='already open'):
        writer.open()
    with pytest.raises(RecorderError, match=r"'/clock' was not added; call add_topic\(\)"):
        writer.write('/clock', data, 0)
    channel = writer.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
    assert writer.add_topic('/clock', 'rosgraph_msgs/msg/Clock') == channel
    with pytest.raises(RecorderError, match="'/clock' was already added as rosgraph_msgs/msg/Cl"):
        writer.add_topic('/clock', 'sensor_msgs/msg/JointState')
    with pytest.raises(RecorderError, match='with other QoS'):
        writer.add_topic('/clock', 'rosgraph_msgs/msg/Clock', '[]')
    with pytest.raises(RecorderError, match='unknown message type sensor_msgs/msg/NoSuch'):
        writer.add_topic('/x', 'sensor_msgs/msg/NoSuch')
    with pytest.raises(RecorderError, match="unknown message package 'no_such_msgs'"):
        writer.add_topic('/x', 'no_such_msgs/msg/Thing')
    with pytest.raises(RecorderError, match='not of the form pkg/msg/Type'):
        writer.add_topic('/x', 'JointState')
    with pytest.raises(RecorderError, match='must be absolute'):
        writer.add_topic('clock2', 'rosgraph_msgs/msg/Clock')
    with pytest.raises(RecorderError, match=r'QoS profiles .* YAML list'):
        writer.add_topic('/clock2', 'rosgraph_msgs/msg/Clock', 'reliability: reliable')
    with pytest.raises(RecorderError, match='log_time_ns'):
        writer.write('/clock', data, -1)
    with pytest.raises(RecorderError, match='publish_time_ns'):
        writer.write('/clock', data, 0, 2**64)
    with pytest.raises(RecorderError, match='sequence'):
        writer.write('/clock', data, 0, sequence=2**32)
    with pytest.raises(RecorderError, match='must be bytes'):
        writer.write('/clock', 'text', 0)  # type: ignore[arg-type]
    writer.write('/clock', data, 5, sequence=7)
    writer.close()
    writer.close()  # a second close does nothing
    with pytest.raises(RecorderError, match='is closed'):
        writer.write('/clock', data, 6)
    with pytest.raises(RecorderError, match='cannot be reopened'):
        writer.open()
    assert [r.sequence for r in read_bag(tmp_path / 'bag').records['/clock']] == [7]
    with pytest.raises(RecorderError, match="compression 'gzip'"):
        BagWriter(tmp_path / 'other', compression='gzip')  # type: ignore[arg-type]
    with pytest.raises(RecorderError, match='flush_every_messages'):
        BagWriter(tmp_path / 'other', flush_every_messages=0)


def test_exception_in_block_still_closes_the_bag(tmp_path: Path) -> None:
    with pytest.raises(ZeroDivisionError), BagWriter(tmp_path / 'bag') as writer:
        writer.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
        writer.write('/clock', serialize_message(clock(1)), 1)
        _ = 1 / 0
    assert (tmp_path / 'bag' / 'metadata.yaml').exists()
    assert read_bag(tmp_path / 'bag').message_count('/clock') == 1
