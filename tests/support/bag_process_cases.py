"""Messages and a write schedule shared by the bag-writer-process tests (also imported by their child processes)."""
from __future__ import annotations

import time
from functools import cache
from pathlib import Path

from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from jaw_tasks.bag.writer import BagWriter
from jaw_tasks.bag.writer_process import BagWriterProcess

#: One millisecond, ns.
MS = 1_000_000
#: The message type of both topics.
TYPE = 'sensor_msgs/msg/JointState'


@cache
def joint_state(i: int) -> bytes:
    """A distinct small message per index (serialized once: rclpy leaves padding bytes uninitialised)."""
    return serialize_message(JointState(name=['a', 'b'], position=[float(i), -float(i)]))


def write_schedule(writer: BagWriter | BagWriterProcess, n: int) -> None:
    """Two topics, interleaved, 1 ms apart; publish time 1 µs before the log time."""
    writer.add_topic('/one', TYPE)
    writer.add_topic('/two', TYPE)
    for i in range(n):
        writer.write('/one' if i % 3 else '/two', joint_state(i), i * MS + 1000, i * MS)


def exited(pid: int, timeout_s: float = 30.0) -> bool:
    """Wait until process ``pid`` has gone or is a zombie (exited, not yet reaped by its parent)."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        try:
            state = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()[0]
        except FileNotFoundError:
            return True
        if state in ('Z', 'X'):
            return True
        time.sleep(0.02)
    return False
