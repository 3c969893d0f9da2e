"""jaw_tasks.bag.reader against rosbags and mcap-ros2: counts, values, bytes, cut and damaged files."""
from __future__ import annotations

import array
import dataclasses
import random
import re
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader

from jaw_tasks.bag.reader import BagContents, read_bag
from jaw_tasks.core.errors import BagError
from jaw_tasks.ros.message_types import decode_topic
from jaw_tasks.wire.msgdefs import message_definition
from tests.support.bag_cases import (
    TOPICS,
    WrittenBag,
    chunk_messages,
)


def plain(value: Any) -> Any:
    """Turn a message of any of the three readers into comparable plain data."""
    if isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, (bytes, bytearray)):  # rclpy gives a 'byte' field as b'\x01'
        return value[0] if len(value) == 1 else list(value)
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (np.ndarray, list, tuple, array.array)):
        return [plain(v) for v in (value.tolist() if isinstance(value, np.ndarray) else value)]
    if hasattr(value, 'get_fields_and_field_types'):  # rclpy
        names = list(value.get_fields_and_field_types())
    elif dataclasses.is_dataclass(value):  # rosbags
        names = [f.name for f in dataclasses.fields(value)]
    else:  # mcap_ros2
        names = list(type(value).__slots__)
    return {name: plain(getattr(value, name)) for name in names
            if not name.startswith('_') and not name.isupper()}  # no rosbags constants


def assert_prefix(bag: BagContents, written: WrittenBag, count: int) -> None:
    """Check that ``bag`` holds exactly the first ``count`` messages written."""
    for topic, records in bag.records.items():
        expected = written.order[:count].count(topic)
        assert [r.data for r in records] == [s.data for s in written.sent[topic][:expected]]
    assert bag.message_count() == count


def test_anyreader_reads_counts_and_values(written: WrittenBag) -> None:
    got: dict[str, list[tuple[int, Any]]] = {}
    with AnyReader([written.folder]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        types = {c.topic: c.msgtype for c in reader.connections}
        for connection, timestamp, rawdata in reader.messages():
            decoded = reader.deserialize(rawdata, connection.msgtype)
            got.setdefault(connection.topic, []).append((timestamp, decoded))
    assert counts == {topic: len(sent) for topic, sent in written.sent.items()}
    assert types == {topic: spec[0] for topic, spec in TOPICS.items()}
    for topic, sent in written.sent.items():
        assert [t for t, _ in got[topic]] == [s.log_time_ns for s in sent]
        assert [plain(m) for _, m in got[topic]] == [plain(s.msg) for s in sent], topic


def test_mcap_ros2_decodes_values(written: WrittenBag) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', DeprecationWarning)
        from mcap_ros2.reader import read_ros2_messages  # imported here: warns on import

        got: dict[str, list[Any]] = {}
        for item in read_ros2_messages(written.mcap_path, log_time_order=False):
            got.setdefault(item.channel.topic, []).append(item)
    for topic, sent in written.sent.items():
        items = got[topic]
        assert [i.log_time_ns for i in items] == [s.log_time_ns for s in sent]
        assert [i.publish_time_ns for i in items] == [s.publish_time_ns for s in sent]
        assert [i.sequence_count for i in items] == list(range(1, len(sent) + 1))
        assert [plain(i.ros_msg) for i in items] == [plain(s.msg) for s in sent], topic


@pytest.mark.parametrize('which', ['folder', 'mcap file'])
def test_read_bag_returns_identical_bytes(written: WrittenBag, which: str) -> None:
    bag = read_bag(written.folder if which == 'folder' else written.mcap_path)
    assert not bag.truncated
    assert bag.problem is None
    assert [(t.name, t.type_name) for t in bag.topics] == [(k, v[0]) for k, v in TOPICS.items()]
    for topic, sent in written.sent.items():
        records = bag.records[topic]
        assert [r.data for r in records] == [s.data for s in sent]
        assert [r.log_time_ns for r in records] == [s.log_time_ns for s in sent]
        assert [r.publish_time_ns for r in records] == [s.publish_time_ns for s in sent]
        assert [r.sequence for r in records] == list(range(1, len(sent) + 1))
        assert decode_topic(bag, topic) == [s.msg for s in sent]
        assert bag.topic(topic).type_hash == message_definition(TOPICS[topic][0]).type_hash
    assert bag.message_count() == sum(len(s) for s in written.sent.values())
    with pytest.raises(BagError, match="no topic '/nope'"):
        bag.topic('/nope')


def test_cut_file_reads_complete_chunks(written: WrittenBag, tmp_path: Path) -> None:
    with written.mcap_path.open('rb') as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None
    third = summary.chunk_indexes[2]
    cut = tmp_path / 'cut_0.mcap'
    cut.write_bytes(written.mcap_path.read_bytes()[:third.chunk_start_offset + 100])
    with pytest.raises(BagError, match=re.escape(str(cut)) + ': truncated after'):
        read_bag(cut)
    bag = read_bag(cut, allow_truncated=True)
    assert bag.truncated
    assert_prefix(bag, written, sum(len(c) for c in chunk_messages(written.mcap_path)[:2]))


def test_damaged_chunk_is_detected(written: WrittenBag, tmp_path: Path) -> None:
    with written.mcap_path.open('rb') as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None
    second = summary.chunk_indexes[1]
    data = bytearray(written.mcap_path.read_bytes())
    middle = second.chunk_start_offset + second.chunk_length // 2
    data[middle:middle + 16] = bytes(16)
    bad = tmp_path / 'bad_0.mcap'
    bad.write_bytes(bytes(data))
    with pytest.raises(BagError, match=re.escape(str(bad)) + ': damaged after'):
        read_bag(bad)
    bag = read_bag(bad, allow_truncated=True)
    assert bag.truncated
    assert_prefix(bag, written, len(chunk_messages(written.mcap_path)[0]))


@pytest.mark.parametrize('allow_truncated', [False, True])
def test_garbage_file_is_not_a_bag(tmp_path: Path, allow_truncated: bool) -> None:
    garbage = tmp_path / 'garbage.mcap'
    garbage.write_bytes(random.Random(7).randbytes(10_000))
    with pytest.raises(BagError, match=re.escape(str(garbage)) + ': not an MCAP file'):
        read_bag(garbage, allow_truncated=allow_truncated)
    with pytest.raises(BagError, match=re.escape(str(tmp_path / 'missing'))):
        read_bag(tmp_path / 'missing', allow_truncated=allow_truncated)


def test_bad_metadata_yaml_names_the_file(tmp_path: Path) -> None:
    (tmp_path / 'metadata.yaml').write_text('rosbag2_bagfile_information: [1, 2')
    with pytest.raises(BagError, match=re.escape(str(tmp_path / 'metadata.yaml'))):
        read_bag(tmp_path)
