"""jaw_tasks.ros.graph with one process per node: equality with the library, signals, start-up checks."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
import yaml

from jaw_tasks.bag.reader import read_bag
from jaw_tasks.core.errors import BagError
from jaw_tasks.core.loop import RunConfig
from jaw_tasks.core.tasks import make_task
from jaw_tasks.ros.domain import DOMAIN_IDS
from jaw_tasks.ros.graph import (
    graph_parameters,
    node_command,
    node_environment,
)
from jaw_tasks.ros.message_types import decode_topic
from jaw_tasks.wire import messages as m
from tests.support.paths import REPO_ROOT as ROOT
from tests.support.paths import checkout_env
from tests.support.ros_graph_cases import SHORT, assert_series_equal, library


def _start_nodes(tmp_path: Path, task_options: dict[str, float], *, overrides: dict[str, dict] | None = None):
    """Start the four node processes (as ros2 run would) on a params file of the graph."""
    task = make_task('rest_to_open', **task_options)
    params = graph_parameters('rest_to_open', task, RunConfig(), tmp_path / 'bag', task_options=task_options)
    for node, values in (overrides or {}).items():
        params[node].update(values)
    params_file = tmp_path / 'params.yaml'
    params_file.write_text(yaml.safe_dump({n: {'ros__parameters': p} for n, p in params.items()}))
    env = node_environment()
    return {name: subprocess.Popen(node_command(name, params_file, tmp_path / f'{name}.yaml'), env=env,
                                   stderr=subprocess.PIPE) for name in ('recorder', 'inverse_controller',
                                                                        'task_streamer', 'simulator')}


def _stop(procs: dict[str, subprocess.Popen]) -> None:
    for proc in procs.values():
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
    for proc in procs.values():
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def _children(pid: int) -> list[int]:
    """Process ids of the children of ``pid`` (Linux /proc)."""
    return [int(p) for p in Path(f'/proc/{pid}/task/{pid}/children').read_text().split()]


def test_a_node_environment_taken_before_any_graph_carries_the_graph_s_domain() -> None:
    """A child started before the graph (a tracker driver) is given the domain the graph will use."""
    code = ('from jaw_tasks.ros.graph import node_environment\nfrom jaw_tasks.ros.domain import ensure_domain\n'
            "env = node_environment()\nprint(env.get('ROS_DOMAIN_ID'), ensure_domain())\n")
    env = checkout_env()
    env.pop('ROS_DOMAIN_ID', None)
    given, used = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True, text=True, timeout=120,
                                 check=True).stdout.split()
    assert given == used and int(used) in DOMAIN_IDS  # a claimed domain, not the default 0


SIGINT_SCRIPT = textwrap.dedent("""
    import json, sys
    from pathlib import Path
    from jaw_tasks.core.loop import RunConfig
    from jaw_tasks.ros.graph import run_graph
    run = run_graph('rest_to_open', RunConfig(), Path(sys.argv[1]), task_options={'duration_s': 20.0})
    print(json.dumps({'status': run.exit_status, 'published': run.published, 'recorded': run.recorded}))
""")


def _run_module(module: str, *args: str, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-m', module, '--ros-args', *args], env=node_environment(),
                          capture_output=True, text=True, timeout=timeout)


#: Parameters every rclpy node declares itself.
ROS_BUILTIN_PARAMETERS = ('use_sim_time', 'start_type_description_service')


def _flatten(tree: dict, prefix: str = '') -> dict:
    out = {}
    for key, value in tree.items():
        if isinstance(value, dict):
            out.update(_flatten(value, f'{prefix}{key}.'))
        else:
            out[f'{prefix}{key}'] = value
    return out


@pytest.mark.slow
@pytest.mark.ros
def test_processes_graph_equals_library_loop(processes) -> None:
    assert processes.exit_status == 0, processes.errors
    assert_series_equal(processes.series, library('rest_to_open', SHORT), atol=1e-9)


def _states_on_disk(mcap: Path) -> int:
    """``/jaw/state`` messages in the complete chunks of the bag file being written (0 before its header)."""
    try:
        return read_bag(mcap, allow_truncated=True).message_count(m.STATE)
    except BagError:
        return 0


#: The recorder is killed once this many states are on disk, whatever the machine's speed.
KILL_AFTER_STATES = 100
#: Only a hung process takes this long, s (a guard, not a measure of speed).
HANG_GUARD_S = 600.0


@pytest.mark.slow
@pytest.mark.ros
@pytest.mark.parametrize('writer_too', [False, True])
def test_recorder_killed_with_sigkill_leaves_a_readable_bag(tmp_path: Path, writer_too: bool) -> None:
    """SIGKILL of the recorder: its writer process closes the bag with all it was sent. SIGKILL of
    both: the bag is readable up to its last complete chunk.

    The kill follows a condition seen in the bag (:data:`KILL_AFTER_STATES` states in complete
    chunks), not a delay or a file size, so the bag holds at least those on any machine.
    """
    procs = _start_nodes(tmp_path, {'duration_s': 20.0})
    mcap = tmp_path / 'bag' / 'bag_0.mcap'
    try:
        on_disk, hang_guard = 0, time.monotonic() + HANG_GUARD_S
        while on_disk <= KILL_AFTER_STATES and procs['simulator'].poll() is None and time.monotonic() < hang_guard:
            time.sleep(0.05)
            on_disk = _states_on_disk(mcap)
        assert procs['simulator'].poll() is None, 'the run ended before the recorder could be killed'
        (writer,) = _children(procs['recorder'].pid)
        procs['recorder'].kill()
        if writer_too:
            os.kill(writer, signal.SIGKILL)
        procs['recorder'].wait()
        # reparented: reaped by init once it has closed the bag (or been killed)
        while Path(f'/proc/{writer}').exists() and time.monotonic() < hang_guard:
            time.sleep(0.05)
    finally:
        _stop(procs)
    assert (tmp_path / 'bag' / 'metadata.yaml').exists() != writer_too
    contents = read_bag(tmp_path / 'bag', allow_truncated=writer_too)
    assert contents.truncated == writer_too
    stamps = [msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec for msg in decode_topic(contents, m.STATE)]
    assert len(stamps) >= on_disk > KILL_AFTER_STATES  # what was on disk at the kill, and (writer alive) more
    assert stamps == [i * 1_000_000 for i in range(len(stamps))]  # a gap-free prefix of the run


@pytest.mark.slow
@pytest.mark.ros
def test_sigint_finalises_the_bag(tmp_path: Path) -> None:
    env = node_environment()
    proc = subprocess.Popen([sys.executable, '-c', SIGINT_SCRIPT, str(tmp_path)], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    mcap = tmp_path / 'bag' / 'bag_0.mcap'
    deadline = time.monotonic() + 90
    while (not mcap.exists() or mcap.stat().st_size < 100_000) and time.monotonic() < deadline:
        time.sleep(0.1)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err.decode()
    report = json.loads(out.decode().strip().splitlines()[-1])
    assert report['status'] == 130
    metadata = yaml.safe_load((tmp_path / 'bag' / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    in_metadata = {t['topic_metadata']['name']: t['message_count'] for t in metadata['topics_with_message_count']}
    contents = read_bag(tmp_path / 'bag')
    assert not contents.truncated
    assert in_metadata == {t.name: contents.message_count(t.name) for t in contents.topics} == report['recorded']
    for topic, count in report['published'].items():
        assert report['recorded'].get(topic, 0) == count, topic


@pytest.mark.ros
@pytest.mark.parametrize(('module', 'param', 'value'), [
    ('jaw_tasks.ros.nodes.controller', 'controller.w_l2', '-1.0'),
    ('jaw_tasks.ros.nodes.controller', 'controller.bounds', 'RSM:0.5:0.2'),
    ('jaw_tasks.ros.nodes.simulator', 'model.variant', 'dog'),
    ('jaw_tasks.ros.nodes.simulator', 'h_s', '0.5'),
    ('jaw_tasks.ros.nodes.streamer', 'task', 'chew'),
])
def test_invalid_parameter_refuses_start_up(module: str, param: str, value: str) -> None:
    result = _run_module(module, '-p', f'{param}:={value}')
    assert result.returncode == 2
    assert param.rsplit('.', maxsplit=1)[-1] in result.stderr and 'invalid parameter' in result.stderr


@pytest.mark.ros
def test_node_processes_import_this_checkout_not_the_working_directorys(tmp_path: Path) -> None:
    """node_command starts ``python -P -m``: a working directory with another jaw_sim is not imported."""
    (tmp_path / 'jaw_sim').mkdir()
    (tmp_path / 'jaw_sim' / '__init__.py').write_text("raise ImportError('the working directory jaw_sim')\n")
    params = tmp_path / 'params.yaml'
    params.write_text(yaml.safe_dump({'simulator': {'ros__parameters': {'h_s': 0.5}}}))
    result = subprocess.run(node_command('simulator', params, tmp_path / 'report.yaml'), env=node_environment(),
                            cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert 'the working directory jaw_sim' not in result.stderr
    assert result.returncode == 2 and 'h_s' in result.stderr and 'invalid parameter' in result.stderr


@pytest.mark.ros
def test_yaml_defaults_equal_library_defaults(tmp_path: Path) -> None:
    """Every node's declared defaults (= the libraries') equal config/<node>.yaml, and are described."""
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    from jaw_tasks.ros.nodes.controller import InverseControllerNode
    from jaw_tasks.ros.nodes.recorder import RecorderNode
    from jaw_tasks.ros.nodes.simulator import SimulatorNode
    from jaw_tasks.ros.nodes.streamer import TaskStreamerNode

    context = Context()
    rclpy.init(context=context)
    nodes = []
    try:
        for cls, name in ((SimulatorNode, 'simulator'), (InverseControllerNode, 'inverse_controller'),
                          (TaskStreamerNode, 'task_streamer'), (RecorderNode, 'recorder')):
            extra = [Parameter('bag_path', value=str(tmp_path / 'bag'))] if name == 'recorder' else []
            node = cls(context=context, parameter_overrides=extra)
            nodes.append(node)
            names = [p for p in node.get_parameters_by_prefix('') if p not in ROS_BUILTIN_PARAMETERS]
            declared = {p: node.get_parameter(p).value for p in names}
            declared.pop('bag_path', None)
            text = yaml.safe_load((ROOT / 'config' / f'{name}.yaml').read_text())[name]['ros__parameters']
            in_yaml = _flatten(text)
            assert in_yaml.pop('use_sim_time') is True
            in_yaml.pop('bag_path', None)
            if name == 'simulator':
                assert in_yaml.pop('duration_s') == 0.5 and declared.pop('duration_s') == 0.0
            assert declared == in_yaml, name
            for p in names:
                assert node.describe_parameter(p).description, p
    finally:  # a failed comparison must not leave a node on the session's domain for the tests after it
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
