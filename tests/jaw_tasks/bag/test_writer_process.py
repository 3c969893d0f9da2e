"""Tests of jaw_tasks.bag.writer_process: the bag written by a child process, its errors and crashes."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from rosbags.highlevel import AnyReader

from jaw_tasks.bag.reader import read_bag
from jaw_tasks.bag.writer import BagWriter
from jaw_tasks.bag.writer_process import BagWriterProcess
from jaw_tasks.core.errors import RecorderError
from tests.support.bag_process_cases import MS, TYPE, exited, joint_state, write_schedule
from tests.support.paths import checkout_env

PARENT = textwrap.dedent("""\
    import os, signal, sys
    from tests.support.bag_process_cases import joint_state, write_schedule
    from jaw_tasks.bag.writer_process import BagWriterProcess
    writer = BagWriterProcess(sys.argv[1], batch_messages=10_000, batch_interval_s=600)
    writer.open()
    write_schedule(writer, 300)
    writer.flush()  # the child holds these 300
    for i in range(300, 320):  # queued, never sent
        writer.write('/one', joint_state(i), i * 1_000_000 + 1000, i * 1_000_000)
    print(writer.pid, flush=True)
    os.kill(os.getpid(), signal.SIGKILL)
""")


def test_writes_the_records_the_inline_writer_writes(tmp_path: Path) -> None:
    with BagWriter(tmp_path / 'inline') as inline:
        write_schedule(inline, 500)
    with BagWriterProcess(tmp_path / 'child', batch_messages=7) as child:
        write_schedule(child, 500)
        assert child.pid is not None and child.pid != os.getpid()
    assert child.message_count == 500
    expected, got = read_bag(tmp_path / 'inline'), read_bag(tmp_path / 'child')
    assert not got.truncated and (tmp_path / 'child' / 'metadata.yaml').exists()
    for topic in ('/one', '/two'):
        assert [(r.data, r.log_time_ns, r.publish_time_ns, r.sequence) for r in got.records[topic]] == \
            [(r.data, r.log_time_ns, r.publish_time_ns, r.sequence) for r in expected.records[topic]]
    with AnyReader([tmp_path / 'child']) as reader:
        assert sum(1 for _ in reader.messages()) == 500


def test_write_many_writes_what_write_writes(tmp_path: Path) -> None:
    """Lists of messages (as the recorder hands over each poll), across batch boundaries, in order."""
    with BagWriter(tmp_path / 'inline') as inline:
        write_schedule(inline, 100)
    with BagWriterProcess(tmp_path / 'child', batch_messages=7) as child:
        child.add_topic('/one', TYPE)
        child.add_topic('/two', TYPE)
        messages = [('/one' if i % 3 else '/two', joint_state(i), i * MS + 1000, i * MS) for i in range(100)]
        start = 0
        for size in (1, 0, 5, 9, 30, 55):
            child.write_many(messages[start:start + size])
            start += size
    assert child.message_count == 100
    expected, got = read_bag(tmp_path / 'inline'), read_bag(tmp_path / 'child')
    for topic in ('/one', '/two'):
        assert [(r.data, r.log_time_ns, r.publish_time_ns, r.sequence) for r in got.records[topic]] == \
            [(r.data, r.log_time_ns, r.publish_time_ns, r.sequence) for r in expected.records[topic]]


def test_child_imports_this_checkout_not_the_working_directorys(tmp_path: Path,
                                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    """``python -m`` would put the working directory first on the path; the child is started with -P."""
    other = tmp_path / 'other'
    (other / 'jaw_tasks').mkdir(parents=True)
    (other / 'jaw_tasks' / '__init__.py').write_text("raise ImportError('the working directory's jaw_tasks')\n")
    monkeypatch.chdir(other)
    with BagWriterProcess(tmp_path / 'bag') as writer:
        write_schedule(writer, 10)
    assert read_bag(tmp_path / 'bag').message_count() == 10


def test_options_are_checked_before_the_child_starts(tmp_path: Path) -> None:
    with pytest.raises(RecorderError, match="compression 'gzip' is not one of"):
        BagWriterProcess(tmp_path / 'a', compression='gzip')
    with pytest.raises(RecorderError, match='batch_messages must be a positive integer, got 0'):
        BagWriterProcess(tmp_path / 'a', batch_messages=0)
    with pytest.raises(RecorderError, match='batch_interval_s must be a positive number of seconds, got -1'):
        BagWriterProcess(tmp_path / 'a', batch_interval_s=-1)
    (tmp_path / 'exists').mkdir()
    with pytest.raises(RecorderError, match='exists already, not overwriting'):
        BagWriterProcess(tmp_path / 'exists')
    with pytest.raises(RecorderError, match='is not open; call open'):
        BagWriterProcess(tmp_path / 'a').write('/one', b'', 0)


def test_an_error_in_the_child_is_raised_with_its_message(tmp_path: Path) -> None:
    writer = BagWriterProcess(tmp_path / 'bag', batch_messages=1000)
    writer.open()
    write_schedule(writer, 10)
    writer.send()
    writer.write('/one', joint_state(10), -5)  # the child refuses the time
    with pytest.raises(RecorderError, match=r"bag writer process for .*: log_time_ns for '/one' must be an int"):
        writer.close()
    assert exited(writer.pid)
    bag = read_bag(tmp_path / 'bag')  # the child closed the bag with what it had written
    assert bag.message_count() == 10
    with pytest.raises(RecorderError, match='is closed'):
        writer.write('/one', joint_state(11), 11 * MS)
        writer.send()


def test_an_unknown_type_is_reported_by_the_next_send(tmp_path: Path) -> None:
    writer = BagWriterProcess(tmp_path / 'bag')
    writer.open()
    writer.add_topic('/x', 'no_such_msgs/msg/Thing')  # queued: no error yet
    with pytest.raises(RecorderError, match="unknown message package 'no_such_msgs'"):
        writer.flush()  # the child stops at the topic; its failure is the reply
    assert exited(writer.pid)


def test_a_killed_parent_leaves_a_closed_bag_of_what_it_sent(tmp_path: Path) -> None:
    script = tmp_path / 'parent.py'
    script.write_text(PARENT)
    env = checkout_env()
    proc = subprocess.run([sys.executable, str(script), str(tmp_path / 'bag')], capture_output=True, text=True,
                          env=env, timeout=120, check=False)
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    assert exited(int(proc.stdout.strip()))
    bag = read_bag(tmp_path / 'bag')  # complete: summary and metadata.yaml, not truncated
    assert not bag.truncated and (tmp_path / 'bag' / 'metadata.yaml').exists()
    assert bag.message_count() == 300  # all it sent; the 20 unsent are lost, as documented
    assert [r.log_time_ns for r in bag.records['/two']] == [i * MS + 1000 for i in range(0, 300, 3)]


def test_the_child_ignores_sigint_and_a_killed_child_is_an_error(tmp_path: Path) -> None:
    writer = BagWriterProcess(tmp_path / 'bag', flush_every_messages=50)
    writer.open()
    write_schedule(writer, 200)
    writer.flush()
    os.kill(writer.pid, signal.SIGINT)  # a Ctrl-C reaches the whole process group
    writer.write('/one', joint_state(200), 200 * MS + 1000)
    writer.flush()  # still alive
    os.kill(writer.pid, signal.SIGKILL)
    assert exited(writer.pid)
    writer.write('/one', joint_state(201), 201 * MS + 1000)
    with pytest.raises(RecorderError, match=r'bag writer process for .* has ended \(exit code -9\)'):
        writer.flush()
    bag = read_bag(tmp_path / 'bag', allow_truncated=True)
    assert bag.truncated and bag.message_count() == 201  # every flushed chunk
