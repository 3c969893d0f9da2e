"""The graph's bags decode with Foxglove's own decoders (npm @mcap/core, @foxglove/rosmsg2-serialization).

``tests/foxglove/decode_bag.mjs`` decodes every message of a bag recorded by the ROS graph and prints
a JSON summary; this test installs its npm packages (``npm install``, in a temporary copy) and checks
the summary against the bag as Python reads it: every topic and message decodes, the fragment mesh
is a TRIANGLE_LIST with triangles, the muscles a LINE_LIST with one colour per point, the bite force
an arrow, and the values equal rclpy's. Skipped only when npm is not installed.
"""
from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from rclpy.serialization import deserialize_message
from visualization_msgs.msg import Marker, MarkerArray

from jaw_tasks.bag.reader import read_bag
from jaw_tasks.core.loop import RunConfig
from jaw_tasks.ros.graph import run_graph
from jaw_tasks.wire.messages import (
    MARKERS,
    MUSCLES,
    STATE,
    joint_state_from_cdr,
    state_from_cdr,
)
from tests.support.npm_packages import NPM, installed_copy
from tests.support.paths import REPO_ROOT

#: The module fixture runs the ROS graph; the decoders need npm.
pytestmark = [pytest.mark.ros, pytest.mark.skipif(
    NPM is None, reason='npm is not installed: the Foxglove decoder check needs Node.js and npm '
                        '(apt-get install nodejs npm)')]



DECODER = REPO_ROOT / 'tests' / 'support' / 'foxglove'


CLENCH = {'duration_s': 0.1, 'force_ramp_s': 0.05}


N_MUSCLE_LINES = 14


@pytest.fixture(scope='module')
def decoder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A copy of tests/foxglove with its npm packages installed; the decoder script."""
    return installed_copy(DECODER, 'decode_bag.mjs', tmp_path_factory.mktemp('foxglove'))


@pytest.fixture(scope='module')
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A clench (so the bite-force arrow shows) recorded by the ROS graph, markers at 30 Hz."""
    run = run_graph('clench_ip', RunConfig(), tmp_path_factory.mktemp('graph'), task_options=CLENCH, timeout_s=120)
    assert run.exit_status == 0, run.errors
    return run.bag_path


@pytest.fixture(scope='module')
def decoded(decoder: Path, bag: Path) -> dict:
    """The decoder's JSON summary of the bag."""
    mcap = next(bag.glob('*.mcap'))
    done = subprocess.run([shutil.which('node') or 'node', str(decoder), str(mcap)], capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


def _markers(entry: list[dict], ns: str) -> list[dict]:
    return [m for m in entry if m['ns'] == ns]


def test_every_topic_and_message_decodes(decoded: dict, bag: Path) -> None:
    contents = read_bag(bag)
    assert decoded['profile'] == 'ros2'
    assert set(decoded['topics']) == {t.name for t in contents.topics}
    for topic in contents.topics:
        entry = decoded['topics'][topic.name]
        assert entry['type'] == topic.type_name
        assert entry['count'] == contents.message_count(topic.name) > 0, topic.name


def test_markers_show_mesh_muscles_target_and_bite_force(decoded: dict, bag: Path) -> None:
    arrays = decoded['topics'][MARKERS]['markers']
    static, dynamic = arrays[0], arrays[1:]
    assert dynamic, 'no per-frame markers'
    skull = _markers(static, 'skull')
    assert skull and all(m['type'] == Marker.TRIANGLE_LIST and m['points'] > 0 and m['points'] % 3 == 0
                         for m in skull)
    records = read_bag(bag).records[MARKERS]
    for summary, record in zip(dynamic, records[1:]):
        python = {(m.ns, m.id): m for m in deserialize_message(record.data, MarkerArray).markers}
        (fragment,) = _markers(summary, 'fragment')
        assert fragment['type'] == Marker.TRIANGLE_LIST and fragment['points'] > 0 and fragment['points'] % 3 == 0
        assert fragment['points'] == len(python['fragment', 0].points)
        assert fragment['pose']['orientation']['w'] == python['fragment', 0].pose.orientation.w
        (muscles,) = _markers(summary, 'muscles')
        assert muscles['type'] == Marker.LINE_LIST and muscles['points'] == muscles['colors'] == 2 * N_MUSCLE_LINES
        assert any(m['type'] == Marker.LINE_LIST and m['action'] == Marker.ADD for m in _markers(summary, 'target'))
        assert all(m['frame_id'] == 'skull' for m in summary if m['action'] == Marker.ADD)
    arrows = [m for summary in dynamic for m in _markers(summary, 'bite_force') if m['action'] == Marker.ADD]
    assert arrows and all(m['type'] == Marker.ARROW and m['points'] == 2 for m in arrows)


def test_decoded_values_equal_the_recorded_ones(decoded: dict, bag: Path) -> None:
    contents = read_bag(bag)
    t_ns, state = state_from_cdr(contents.records[STATE][0].data, np.zeros(3))
    odometry = decoded['topics'][STATE]['first']
    stamp = odometry['header']['stamp']
    assert stamp['sec'] * 10**9 + stamp['nanosec'] == t_ns
    position = odometry['pose']['pose']['position']
    assert [position[k] for k in 'xyz'] == state.com_m.tolist()  # com of a zero-com body: its origin
    twist = odometry['twist']['twist']
    assert [twist['linear'][k] for k in 'xyz'] + [twist['angular'][k] for k in 'xyz'] == state.twist.tolist()
    muscles = joint_state_from_cdr(contents.records[MUSCLES][0].data)
    first = decoded['topics'][MUSCLES]['first']
    assert first['name'] == muscles.names
    assert first['position'] == muscles.position.tolist() and first['effort'] == muscles.effort.tolist()
