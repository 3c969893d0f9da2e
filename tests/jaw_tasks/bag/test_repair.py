"""Issue 17, part 4: a bag whose writer process was SIGKILLed is recovered by ``jaw-lab bag repair``.

The recovered bag is read back by two independent readers (rosbags' AnyReader, mcap_ros2), and
holds exactly the messages of the chunks the writer had handed over.
"""
from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest
from mcap_ros2.reader import read_ros2_messages
from rosbags.highlevel import AnyReader

from jaw_tasks.app.cli import main
from jaw_tasks.bag.reader import read_bag
from jaw_tasks.bag.status import bag_mark
from jaw_tasks.bag.writer_process import BagWriterProcess
from jaw_tasks.core.errors import BagError
from tests.support.bag_process_cases import MS, exited, joint_state, write_schedule


def killed_bag(folder: Path) -> Path:
    """200 messages flushed to the writer process, which is then SIGKILLed (no summary, no metadata.yaml)."""
    writer = BagWriterProcess(folder, flush_every_messages=50)
    writer.open()
    write_schedule(writer, 200)
    writer.flush()
    os.kill(writer.pid, signal.SIGKILL)
    assert exited(writer.pid)
    return folder


def test_a_killed_writers_bag_is_refused_then_repaired(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bag = killed_bag(tmp_path / 'bag')
    assert not (bag / 'metadata.yaml').exists()
    with pytest.raises(BagError, match=r'truncated .*`jaw-lab bag repair .*bag` recovers'):
        read_bag(bag)
    with pytest.raises(Exception), AnyReader([bag]) as reader:  # noqa: B017 - rosbags refuses it
        list(reader.messages())
    original = (bag / 'bag_0.mcap').read_bytes()

    assert main(['bag', 'repair', str(bag)]) == 0
    out = capsys.readouterr().out
    assert 'recovered 200 messages' in out and 'bag_0.mcap.damaged' in out
    assert (bag / 'bag_0.mcap.damaged').read_bytes() == original  # nothing lost
    status, reason = bag_mark(bag)
    assert status == 'incomplete' and 'recovered by jaw-lab bag repair' in reason

    ours = read_bag(bag)  # closed, not truncated
    assert not ours.truncated and ours.message_count() == 200
    with AnyReader([bag]) as reader:
        got = [(c.topic, c.msgtype, t, raw) for c, t, raw in reader.messages()]
    assert got == [('/one' if i % 3 else '/two', 'sensor_msgs/msg/JointState', i * MS + 1000, joint_state(i))
                   for i in range(200)]
    decoded = list(read_ros2_messages(str(bag / 'bag_0.mcap')))
    assert len(decoded) == 200
    assert [m.ros_msg.position[0] for m in decoded] == [float(i) for i in range(200)]
    assert [m.publish_time_ns for m in decoded] == [i * MS for i in range(200)]

    assert main(['bag', 'repair', str(bag)]) == 0  # a second repair changes nothing
    assert 'nothing to repair' in capsys.readouterr().out


def test_repair_of_something_that_is_not_a_bag(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / 'empty').mkdir()
    assert main(['bag', 'repair', str(tmp_path / 'empty')]) == 2  # bad input, refused (issue 25 item 8)
    err = capsys.readouterr().err
    assert 'Traceback' not in err and f'{tmp_path / "empty"}: neither metadata.yaml nor an .mcap file' in err
