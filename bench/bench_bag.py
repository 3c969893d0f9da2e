"""Benchmark BagWriter on JointState-size messages (24 muscles, ~1 kB of CDR).

Run with the ROS environment set (``source shared/ros_env.sh``) and
``AMENT_PREFIX_PATH`` pointing at the venv::

    python bench/bench_bag.py [--messages 50000]

Prints one row per writer configuration: messages per second for writing
pre-serialized bytes, for serializing with rclpy and writing, and for reading
the bag back with ``read_bag`` (medians of ``--repeats`` runs; the machine is
shared and noisy), plus the file size per message.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, NamedTuple

os.environ.setdefault('FASTDDS_BUILTIN_TRANSPORTS', 'SHM')  # no DDS is started; be safe anyway
os.environ.setdefault('AMENT_PREFIX_PATH', sys.prefix)
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from jaw_tasks.bag.reader import read_bag
from jaw_tasks.bag.writer import BagWriter

MUSCLES = 24
PERIOD_NS = 1_000_000  # one message per ms of log time, as a 1 kHz simulation


class Row(NamedTuple):
    name: str
    write_per_s: float
    serialize_write_per_s: float
    read_per_s: float
    bytes_per_message: float
    chunks_per_s_of_log: float


def joint_state(i: int) -> JointState:
    """A muscle state that changes smoothly, like a simulation's."""
    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(i * PERIOD_NS, 10**9)
    msg.name = [f'muscle_{k:02d}' for k in range(MUSCLES)]
    msg.position = [0.5 + 0.5 * math.sin(1e-3 * i + k) for k in range(MUSCLES)]
    msg.velocity = [0.5 * math.cos(1e-3 * i + k) for k in range(MUSCLES)]
    msg.effort = [100.0 * p for p in msg.position]
    return msg


def run(name: str, folder: Path, datas: list[bytes], msgs: list[Any],
        options: dict[str, Any]) -> Row:
    count = len(datas)
    start = time.perf_counter()
    with BagWriter(folder / 'bytes', **options) as writer:
        writer.add_topic('/muscles', 'sensor_msgs/msg/JointState')
        for i, data in enumerate(datas):
            writer.write('/muscles', data, i * PERIOD_NS)
    write_s = time.perf_counter() - start

    start = time.perf_counter()
    with BagWriter(folder / 'msgs', **options) as writer:
        writer.add_topic('/muscles', 'sensor_msgs/msg/JointState')
        for i, msg in enumerate(msgs):
            writer.write('/muscles', serialize_message(msg), i * PERIOD_NS)
    serialize_s = time.perf_counter() - start

    start = time.perf_counter()
    bag = read_bag(folder / 'bytes')
    read_s = time.perf_counter() - start
    assert bag.message_count() == count

    from mcap.reader import make_reader

    with (folder / 'bytes' / 'bytes_0.mcap').open('rb') as stream:
        summary = make_reader(stream).get_summary()
    chunks = len(summary.chunk_indexes) if summary else 0
    size = (folder / 'bytes' / 'bytes_0.mcap').stat().st_size
    log_s = count * PERIOD_NS / 1e9
    return Row(name, count / write_s, count / serialize_s, count / read_s, size / count,
               chunks / log_s)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n', 1)[0])
    parser.add_argument('--messages', type=int, default=50_000)
    parser.add_argument('--repeats', type=int, default=5)
    args = parser.parse_args()
    msgs = [joint_state(i) for i in range(args.messages)]
    datas = [serialize_message(m) for m in msgs]
    configs = {
        'zstd, default flushing (1000 msgs / 0.5 s)': {},
        'zstd, size-only chunks (768 KiB)': {'flush_every_messages': 10**9,
                                             'flush_interval_ns': 10**18},
        'none, default flushing': {'compression': 'none'},
    }
    print(f'{args.messages} JointState messages of {len(datas[0])} B CDR '
          f'({MUSCLES} muscles), 1 ms apart in log time; Python {sys.version.split()[0]}')
    print()
    print('| writer | write msg/s | serialize+write msg/s | read_bag msg/s '
          '| file B/msg | chunks per s of log |')
    print('|---|---:|---:|---:|---:|---:|')
    with tempfile.TemporaryDirectory(prefix='bench_bag_') as tmp:
        for index, (name, options) in enumerate(configs.items()):
            rows = [run(name, Path(tmp) / f'{index}_{k}', datas, msgs, options)
                    for k in range(args.repeats)]
            row = Row(name, *(statistics.median(column) for column in list(zip(*rows))[1:]))
            print(f'| {row.name} | {row.write_per_s:,.0f} | {row.serialize_write_per_s:,.0f} '
                  f'| {row.read_per_s:,.0f} | {row.bytes_per_message:,.1f} '
                  f'| {row.chunks_per_s_of_log:.1f} |')


if __name__ == '__main__':
    main()
