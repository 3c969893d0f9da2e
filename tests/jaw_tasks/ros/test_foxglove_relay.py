"""The live Foxglove view: a real WebSocket client (tests/support/foxglove_client.py) subscribes on 127.0.0.1.

The relay alone: every graph topic is advertised with encoding cdr and the recorder's ros2msg schema;
the bytes forwarded arrive unchanged and mcap_ros2 decodes them, from the advertised schema, to the
values encoded; a latched topic's first message reaches a client that subscribes later; a port in
use is refused by name. Through the graph (``jaw-lab run --foxglove PORT`` in a process of its own, in one process and
one process per node): what the client receives is what the recorder recorded, byte for byte, the
decoded activations are the run's series at their stamps, and the skull meshes arrive. As ``ros2 run``
starts it (a process with config/foxglove_view.yaml): the same defaults as the library, it serves and
stops on SIGINT.
"""
from __future__ import annotations

import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import yaml

from jaw_tasks.core.errors import GraphError
from jaw_tasks.ros.foxglove_relay import DEFAULT_HOST, DEFAULT_PORT, FoxgloveRelay, FoxgloveViewSettings
from jaw_tasks.ros.graph import node_command, node_environment
from jaw_tasks.wire.messages import (
    ACTIVATIONS,
    GRAPH_TOPICS,
    MARKERS,
    STATE,
    activations_cdr,
    joint_state_from_cdr,
)
from jaw_tasks.wire.msgdefs import message_definition
from tests.support.foxglove_client import LiveClient
from tests.support.paths import REPO_ROOT, checkout_env

pytestmark = pytest.mark.ros

NAMES = ('RAT', 'RMT', 'RPT')
#: ``jaw-lab`` in a fresh Python process (arguments after ``-c CLI``).
CLI = 'import sys; from jaw_tasks.app.cli import main; raise SystemExit(main(sys.argv[1:]))'


def _free_port() -> int:
    with socket.socket() as s:
        s.bind((DEFAULT_HOST, 0))
        return int(s.getsockname()[1])


def _until(condition: Callable[[], bool], timeout_s: float = 60.0, action: Callable[[], None] = lambda: None) -> bool:
    """Run ``action`` and check ``condition`` every 50 ms until it holds (True) or ``timeout_s`` has passed (False)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        action()
        if condition():
            return True
        time.sleep(0.05)
    return False


@pytest.fixture
def relay():
    relay = FoxgloveRelay(GRAPH_TOPICS, port=0)
    yield relay
    relay.close()


def test_channels_carry_the_recorders_schemas(relay: FoxgloveRelay) -> None:
    client = LiveClient(relay.port).start()
    assert client.subscribed.wait(120), client.error
    received = client.stop()
    assert set(received.channels) == set(GRAPH_TOPICS)
    for topic, type_name in GRAPH_TOPICS.items():
        channel = received.channels[topic]
        assert (channel['encoding'], channel['schemaName'], channel['schemaEncoding']) == ('cdr', type_name, 'ros2msg')
        assert channel['schema'] == message_definition(type_name).text


def test_forwarded_bytes_arrive_unchanged_and_decode(relay: FoxgloveRelay) -> None:
    client = LiveClient(relay.port).start()
    assert client.subscribed.wait(120), client.error
    sent = [activations_cdr(NAMES, [0.1 * k, 0.5, 1.0 - 0.1 * k], 1_000_000 * k) for k in range(5)]
    # the server may take the subscription a moment after the client sent it: send until one arrives
    assert _until(lambda: bool(client.received.payloads(ACTIVATIONS)),
                  action=lambda: relay.forward(ACTIVATIONS, sent[0], 1))
    for k, data in enumerate(sent[1:], 1):
        relay.forward(ACTIVATIONS, data, 1 + k)
    assert _until(lambda: client.received.payloads(ACTIVATIONS)[-1:] == [sent[-1]])
    received = client.stop()
    payloads = received.payloads(ACTIVATIONS)
    assert payloads[-4:] == sent[1:] and set(payloads) <= set(sent), [sent.index(p) for p in payloads]
    last = received.decoded(ACTIVATIONS)[-1]
    assert list(last.name) == list(NAMES) and list(last.position) == pytest.approx([0.4, 0.5, 0.6], abs=1e-15)
    assert (last.header.stamp.sec, last.header.stamp.nanosec) == (0, 4_000_000)
    assert [t for topic, t, _ in received.messages if topic == ACTIVATIONS][-4:] == [2, 3, 4, 5]  # log times, ns


def test_latched_first_message_reaches_a_later_subscriber(relay: FoxgloveRelay) -> None:
    first, later = activations_cdr(NAMES, [0.0, 0.0, 0.0], 0), activations_cdr(NAMES, [1.0, 1.0, 1.0], 1)
    relay.forward(MARKERS, first, 10)  # no client yet: the bytes only stand in for the skull MarkerArray
    relay.forward(MARKERS, later, 11)
    client = LiveClient(relay.port).start()
    assert client.subscribed.wait(120), client.error
    assert _until(lambda: bool(client.received.payloads(MARKERS)))
    assert client.stop().payloads(MARKERS) == [first]
    assert relay.forwarded[MARKERS] == 2


def test_a_port_in_use_is_refused_by_name(relay: FoxgloveRelay) -> None:
    with pytest.raises(GraphError, match=rf'cannot serve on 127.0.0.1:{relay.port} \(port: 0-65535'):
        FoxgloveRelay({ACTIVATIONS: GRAPH_TOPICS[ACTIVATIONS]}, port=relay.port)


@pytest.mark.parametrize('processes', [False, True], ids=['one_process', 'processes'])
def test_the_graph_live_is_what_the_bag_records(tmp_path: Path, processes: bool) -> None:
    """``jaw-lab run --foxglove PORT`` as a user starts it: a process of its own that claims a ROS domain of its own."""
    port = _free_port()
    client = LiveClient(port).start()
    env = {k: v for k, v in checkout_env().items() if k != 'ROS_DOMAIN_ID'}  # the command claims a free one
    command = ['run', 'rest_to_open', '--duration-s', '0.3', '--foxglove', str(port), '--out', str(tmp_path / 'run'),
               *(['--processes'] if processes else [])]
    done = subprocess.run([sys.executable, '-c', CLI, *command], env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    received = client.join()
    assert client.error is None, client.error
    from jaw_tasks.analysis.series import series_from_bag
    from jaw_tasks.bag.reader import read_bag

    bag = tmp_path / 'run' / 'bag'
    contents = read_bag(bag)
    for topic in (ACTIVATIONS, STATE):
        live = received.payloads(topic)
        recorded = [r.data for r in contents.records[topic]]
        assert live and set(live) <= set(recorded), topic  # the recorded bytes, unchanged
    series = series_from_bag(contents)
    rows = {round(t * 1e9): i for i, t in enumerate(series['t_s'])}
    decoded = received.decoded(ACTIVATIONS)
    for message, data in zip(decoded, received.payloads(ACTIVATIONS)):
        i = rows[message.header.stamp.sec * 1_000_000_000 + message.header.stamp.nanosec]
        np.testing.assert_array_equal(message.position, series['activation'][i])
        np.testing.assert_array_equal(joint_state_from_cdr(data).position, message.position)
    markers = received.decoded(MARKERS)
    assert any(m.ns == 'skull' and m.type == 11 and len(m.points) > 0 for a in markers for m in a.markers)
    assert any(m.ns == 'fragment' for a in markers for m in a.markers)


def test_node_as_ros2_run_starts_it(tmp_path: Path) -> None:
    config = yaml.safe_load((REPO_ROOT / 'config' / 'foxglove_view.yaml').read_text())['foxglove_view']
    in_yaml = dict(config['ros__parameters'])
    assert in_yaml.pop('use_sim_time') is True
    defaults = FoxgloveViewSettings()
    assert in_yaml == {'host': defaults.host, 'port': defaults.port, 'poll_period_s': defaults.poll_period_s}
    assert (defaults.host, defaults.port) == (DEFAULT_HOST, DEFAULT_PORT) == ('127.0.0.1', 8765)
    port = _free_port()
    params = tmp_path / 'params.yaml'
    overrides = {**config['ros__parameters'], 'port': port}
    params.write_text(yaml.safe_dump({'foxglove_view': {'ros__parameters': overrides}}))
    proc = subprocess.Popen(node_command('foxglove_view', params, tmp_path / 'report.yaml'), env=node_environment(),
                            stderr=subprocess.PIPE, text=True)
    try:
        client = LiveClient(port).start()
        assert client.subscribed.wait(120), client.error
        assert set(client.stop().channels) == set(GRAPH_TOPICS)
    finally:
        proc.send_signal(signal.SIGINT)
        _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 0, stderr
    assert f'ws://127.0.0.1:{port}' in stderr
    assert yaml.safe_load((tmp_path / 'report.yaml').read_text())['error'] is None
