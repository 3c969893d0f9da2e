"""Tests of jaw_tasks.ros.replay: byte-identical republishing and open-loop re-simulation.

The replay runs in its own process (it sets the loopback-only DDS defaults itself); this process
subscribes raw to every recorded topic and compares bytes and order with the bag.
"""
from __future__ import annotations

import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import yaml

from jaw_tasks.bag.reader import read_bag
from jaw_tasks.core.errors import BagError, TaskError
from jaw_tasks.core.loop import RunConfig
from jaw_tasks.core.tasks import make_task
from jaw_tasks.ros.env import apply_loopback_defaults
from jaw_tasks.ros.graph import GraphRun, run_graph
from jaw_tasks.ros.message_types import message_class
from jaw_tasks.ros.replay import DEFAULT_DEPTH, open_loop, qos_from_recorded, replay
from tests.support.paths import checkout_env
from tests.support.report_cases import LibraryRun, record_library_run

OPEN_LOOP_BOUND_M = 1e-6


REPLAY_TIMEOUT_S = 60.0


#: Time the subscriptions get to match the replay's publishers back (see replay's delay_s).
MATCH_DELAY_S = 1.0


@pytest.fixture(scope='module')
def movement(tmp_path_factory: pytest.TempPathFactory) -> LibraryRun:
    return record_library_run(make_task('open_to_close', duration_s=0.2), tmp_path_factory.mktemp('m') / 'close')


def _profile(**changes: object) -> dict:
    base = {'history': 'unknown', 'depth': 0, 'reliability': 'reliable', 'durability': 'volatile',
            'deadline': {'sec': 9223372036, 'nsec': 854775807}, 'lifespan': {'sec': 9223372036, 'nsec': 854775807},
            'liveliness': 'automatic', 'liveliness_lease_duration': {'sec': 9223372036, 'nsec': 854775807},
            'avoid_ros_namespace_conventions': False}
    return {**base, **changes}


class RawRecorder:
    """Subscribes raw (bytes) to every topic of a bag in its own rclpy context.

    Transient local, keep all: the recorded publishers (the graph's) are transient local, so
    messages sent before this reader has matched a replay publisher still arrive.
    """

    def __init__(self, bag: Path) -> None:
        apply_loopback_defaults()
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import (
            DurabilityPolicy,
            HistoryPolicy,
            QoSProfile,
            ReliabilityPolicy,
        )

        self.contents = read_bag(bag)
        self.expected = sum(len(r) for r in self.contents.records.values())
        self.received: dict[str, list[bytes]] = {t.name: [] for t in self.contents.topics}
        self.times: list[float] = []
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('raw_recorder', context=self.context)
        qos = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
        for topic in self.contents.topics:
            self.node.create_subscription(message_class(topic.type_name), topic.name,
                                          self._callback(topic.name), qos, raw=True)
        self.deadline = time.monotonic() + REPLAY_TIMEOUT_S
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _callback(self, topic: str):
        def take(data: bytes) -> None:
            self.received[topic].append(data)
            self.times.append(time.perf_counter())
        return take

    def _spin(self) -> None:
        while (self.context.ok() and time.monotonic() < self.deadline
               and sum(map(len, self.received.values())) < self.expected):
            self.executor.spin_once(timeout_sec=0.05)

    def close(self) -> None:
        import rclpy
        self.deadline = min(self.deadline, time.monotonic() + 5.0)  # stragglers after the replay ended
        self.thread.join()
        self.node.destroy_node()
        self.executor.shutdown()
        rclpy.try_shutdown(context=self.context)


def _replay_process(bag: Path, rate: float) -> subprocess.Popen:
    code = (f'from jaw_tasks.ros.replay import replay; '
            f'print(replay({str(bag)!r}, rate={rate}, wait_for_subscribers=1, delay_s={MATCH_DELAY_S}))')
    env = checkout_env()
    return subprocess.Popen([sys.executable, '-c', code], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def _replayed(bag: Path, rate: float) -> tuple[RawRecorder, str]:
    """Replay ``bag`` in another process to a raw recorder here; the recorder and the replay's output."""
    recorder = RawRecorder(bag)
    process = _replay_process(bag, rate)
    try:
        out, err = process.communicate(timeout=REPLAY_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        process.kill()
        out, err = process.communicate()
    recorder.close()
    assert process.returncode == 0, err
    return recorder, out


def _padded(data: bytes) -> bytes:
    """``data`` as a subscriber in another process receives it: DDS pads the payload to 4 bytes."""
    return data + bytes(-len(data) % 4)


@pytest.fixture(scope='module')
def graph_movement(tmp_path_factory: pytest.TempPathFactory) -> GraphRun:
    """OPEN->CLOSE (0.1 s) recorded by the one-process ROS graph, without markers (see below)."""
    run = run_graph('open_to_close', RunConfig(), tmp_path_factory.mktemp('graph'), task_options={'duration_s': 0.1},
                    marker_rate_hz=0.0, timeout_s=120)
    assert run.exit_status == 0, run.errors
    return run


def test_qos_follows_the_recorded_profiles() -> None:
    from rclpy.duration import Duration
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, ReliabilityPolicy

    qos = qos_from_recorded(yaml.safe_dump([_profile(durability='transient_local', history='keep_last', depth=7)]))
    assert (qos.reliability, qos.durability, qos.history, qos.depth) == (
        ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL, HistoryPolicy.KEEP_LAST, 7)
    assert qos.deadline == Duration(seconds=0)  # infinite stays the default
    unknown = qos_from_recorded(yaml.safe_dump([_profile(deadline={'sec': 0, 'nsec': 5_000_000})]))
    assert unknown.depth == DEFAULT_DEPTH and unknown.deadline == Duration(nanoseconds=5_000_000)
    mixed = qos_from_recorded(yaml.safe_dump([_profile(durability='transient_local'),
                                              _profile(reliability='best_effort')]))
    assert (mixed.reliability, mixed.durability) == (ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.VOLATILE)
    with pytest.raises(BagError, match='not a list'):
        qos_from_recorded('reliability: reliable')


@pytest.mark.ros
@pytest.mark.parametrize('rate', [1.0, 2.0])
def test_replay_payloads_are_byte_identical_and_paced(movement: LibraryRun, rate: float) -> None:
    recorder, out = _replayed(movement.bag, rate)
    for topic, records in recorder.contents.records.items():
        assert recorder.received[topic] == [r.data for r in records], topic
    duration_s = 0.2 - 1e-3  # log times of the first and last step
    assert recorder.times[-1] - recorder.times[0] >= 0.9 * duration_s / rate
    assert f'messages={recorder.expected}' in out


@pytest.mark.ros
def test_replay_of_a_graph_bag_is_byte_identical(graph_movement: GraphRun) -> None:
    # Recorded in one process, the payloads are unpadded; across processes DDS pads them to 4 bytes.
    # Without markers: a skull message over the 512 kB shared-memory segment (717 kB before the
    # skull meshes were cut to 2000 triangles each) let messages of the same burst be lost (see
    # test_report.SKULL_TRIANGLES); the test keeps the burst small either way.
    recorder, _ = _replayed(graph_movement.bag_path, 1.0)
    for topic, records in recorder.contents.records.items():
        assert recorder.received[topic] == [_padded(r.data) for r in records], topic


@pytest.mark.ros
def test_replay_refuses_bad_requests(movement: LibraryRun) -> None:
    with pytest.raises(TaskError, match='--rate: must be a positive number'):
        replay(movement.bag, rate=0.0)
    with pytest.raises(BagError, match="no topic '/nope'"):
        replay(movement.bag, topics=['/nope'])
    with pytest.raises(TaskError, match=r"fewer than 1 subscriber\(s\) after 0.2 s on \['/clock'\]"):
        replay(movement.bag, topics=['/clock'], wait_for_subscribers=1, match_timeout_s=0.2)


def test_open_loop_reproduces_a_movement(movement: LibraryRun) -> None:
    result = open_loop(movement.bag)
    assert result.n_steps == 200
    assert result.max_deviation_m < OPEN_LOOP_BOUND_M


@pytest.mark.ros
def test_open_loop_reproduces_a_graph_movement(graph_movement: GraphRun) -> None:
    assert open_loop(graph_movement.bag_path).max_deviation_m < OPEN_LOOP_BOUND_M


@pytest.mark.ros
def test_open_loop_reproduces_a_graph_clench(tmp_path: Path) -> None:
    run = run_graph('clench_dev15', RunConfig(), tmp_path, task_options={'duration_s': 0.5}, marker_rate_hz=0.0,
                    timeout_s=120)
    assert open_loop(run.bag_path).max_deviation_m < OPEN_LOOP_BOUND_M


def test_open_loop_reproduces_a_clench_started_from_its_recorded_state(tmp_path: Path) -> None:
    # A unilateral clench is unstable open loop (the paper's point): a 1e-16 change of the
    # start grows ~1000-fold per 50 ms. It replays only if the simulator started from exactly the
    # state its first /jaw/state message encodes.
    run = record_library_run(make_task('clench_dev15', duration_s=0.3), tmp_path / 'clench', exact_start=True)
    result = open_loop(run.bag)
    assert result.n_steps == 300
    assert result.max_deviation_m < OPEN_LOOP_BOUND_M
