"""The ROS 2 graph: lock-step equality with the library, recording, shutdown, parameters, real time.

Every test runs DDS in shared memory only (tests/conftest.py). Runs are short (0.1 s of sim time).
"""
from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import time
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
import yaml

from jaw_inverse.settings import ControllerConfig
from jaw_sim.rotations import quaternion_xyzw
from jaw_tasks.analysis.series import late_step_marks
from jaw_tasks.bag.reader import read_bag
from jaw_tasks.core.errors import TaskError
from jaw_tasks.core.loop import RunConfig, run_task
from jaw_tasks.core.tasks import make_task
from jaw_tasks.core.timeseries import TimeSeries
from jaw_tasks.ros.graph import (
    NODE_MODULES,
    graph_parameters,
    node_command,
    node_environment,
    run_graph,
)
from jaw_tasks.ros.message_types import decode_topic
from jaw_tasks.ros.placement import batch_dds_threads, cpu_plan
from jaw_tasks.ros.qos import PUBLISHER_QOS
from jaw_tasks.wire import diagnostics as diag
from jaw_tasks.wire import messages as m

ROOT = Path(__file__).resolve().parent.parent
SHORT = {'duration_s': 0.1}
CLENCH = {'duration_s': 0.1, 'force_ramp_s': 0.05}
#: Columns compared between the graph and the library (activations, pose, muscle and constraint forces).
COMPARED = ('activation', 'p_m', 'quaternion', 'twist', 'incisor_m', 'muscle_length_m', 'muscle_tension_N',
            'muscle_active_N', 'constraint_force_N', 'target_p_m', 'target_quaternion', 'target_force_N',
            'position_error_m', 'orientation_error_rad', 'qp_iterations', 'held')


def library(task_name: str, options: dict[str, float]) -> TimeSeries:
    """The library run of the same task (the reference the graph must reproduce)."""
    return run_task(make_task(task_name, **options))


def assert_series_equal(graph: TimeSeries, library: TimeSeries, *, atol: float, rtol: float = 0.0) -> None:
    """Column-by-column comparison; the message names the first column that differs."""
    assert graph.n == library.n
    for column in COMPARED:
        np.testing.assert_allclose(graph[column], library[column], atol=atol, rtol=rtol, err_msg=column)
    assert graph.qp_status == library.qp_status


#: Columns the graph reproduces to the bit (sent as doubles; the pose goes through the body-origin
#: conversion of the wire format, which rounds at 1e-16).
BIT_IDENTICAL = ('activation', 'twist', 'muscle_tension_N', 'constraint_force_N', 'target_force_N')


def assert_bit_identical(graph: TimeSeries, library: TimeSeries) -> None:
    for column in BIT_IDENTICAL:
        np.testing.assert_array_equal(graph[column], library[column], err_msg=column)


def assert_moves_towards_the_target(incisor_m: np.ndarray, target_m: np.ndarray) -> None:
    """The last incisor position (rows: time) is nearer its target than the start is, by half at least.

    A bound that holds however late the steps are on a loaded machine (late steps hold activations
    the QP computed for the target), and fails for a graph that does not track (e.g. no activations
    reach the simulator: the jaw stays near rest, and the error stays the target's displacement).
    """
    moved_m = np.linalg.norm(target_m[-1] - target_m[0])
    error_m = np.linalg.norm(incisor_m[-1] - target_m[-1])
    assert moved_m > 5e-3 and error_m < 0.5 * moved_m, (error_m, moved_m)


@pytest.fixture(scope='module')
def one_process(tmp_path_factory: pytest.TempPathFactory):
    """REST->OPEN (0.1 s) through the one-process graph."""
    return run_graph('rest_to_open', RunConfig(), tmp_path_factory.mktemp('one'), task_options=SHORT, timeout_s=120)


@pytest.fixture(scope='module')
def processes(tmp_path_factory: pytest.TempPathFactory):
    """REST->OPEN (0.1 s) with one process per node."""
    return run_graph('rest_to_open', RunConfig(), tmp_path_factory.mktemp('procs'), processes=True,
                     task_options=SHORT, timeout_s=180)


# --------------------------------------------------------------------------- lock-step == library

@pytest.mark.ros
def test_lock_step_graph_equals_library_loop(one_process) -> None:
    assert one_process.exit_status == 0, one_process.errors
    assert one_process.steps == 100
    assert_series_equal(one_process.series, library('rest_to_open', SHORT), atol=1e-9)
    assert_bit_identical(one_process.series, library('rest_to_open', SHORT))
    # The stepping time (the simulator's monotonic clock, first step to last) is the span of the
    # recorder's receive times of the first and last /jaw/muscles (the system clock, another
    # process's view), up to their delivery latencies: start-up is excluded, the steps are not.
    muscles = read_bag(one_process.bag_path).records[m.MUSCLES]
    span_s = (muscles[-1].log_time_ns - muscles[0].log_time_ns) * 1e-9
    assert abs(one_process.stepping_time_s - span_s) < 0.1 + 0.25 * span_s, (one_process.stepping_time_s, span_s)
    assert one_process.stepping_time_s < one_process.wall_time_s


@pytest.mark.ros
def test_lock_step_clench_equals_library_loop(tmp_path: Path) -> None:
    run = run_graph('clench_dev15', RunConfig(), tmp_path, task_options=CLENCH, marker_rate_hz=0.0, timeout_s=120)
    assert run.exit_status == 0, run.errors
    reference = library('clench_dev15', CLENCH)
    assert reference['target_force_N'].max() > 100.0
    assert_series_equal(run.series, reference, atol=1e-9)
    assert_bit_identical(run.series, reference)
    assert run.published[m.TARGET_FORCES] == run.recorded[m.TARGET_FORCES] == 100  # t_1 .. t_100


@pytest.mark.ros
def test_force_target_without_a_bite_plane_is_an_error() -> None:
    """A lock-step controller whose model has no bite plane refuses a force target instead of ignoring it
    (it takes its targets when a state arrives)."""
    import rclpy
    from nav_msgs.msg import Odometry
    from rclpy.context import Context
    from rclpy.node import Node
    from sensor_msgs.msg import JointState

    from jaw_tasks.ros.env import StopSignal, make_executor, spin_until
    from jaw_tasks.ros.nodes.controller import InverseControllerNode

    context = Context()
    rclpy.init(context=context)
    try:
        controller = InverseControllerNode(context=context)
        assert not controller.awaits_force_targets
        source = Node('force_source', context=context)
        pub = source.create_publisher(JointState, m.TARGET_FORCES, PUBLISHER_QOS)
        state_pub = source.create_publisher(Odometry, m.STATE, PUBLISHER_QOS)
        state = make_task('rest_to_open').start.state(controller.model)
        source.create_timer(0.05, lambda: (pub.publish(m.forces_cdr({'RBITE': 50.0}, 2_000_000)),
                                           state_pub.publish(m.odometry_cdr(state, controller.model.com_body_m, 0))))
        executor = make_executor(context=context)
        for node in (controller, source):
            executor.add_node(node)
        with StopSignal() as stop:
            assert spin_until(executor, lambda: controller.done, stop, timeout_s=30)
        assert "force target for ['RBITE'] at t = 0.002000 s" in controller.error
        assert 'model.bite_planes' in controller.error
        executor.shutdown()
        for node in (controller, source):  # its target readers must not match the next test's streamer
            node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


@pytest.mark.ros
@pytest.mark.parametrize('period', [1, 10])
def test_streamer_on_the_critical_path_equals_library_loop(tmp_path: Path, period: int) -> None:
    """Lookahead = clock period: the targets of the last step of each period come with the next tick."""
    run = run_graph('rest_to_open', RunConfig(), tmp_path, task_options=SHORT, marker_rate_hz=0.0,
                    clock_period_steps=period, lookahead_steps=period, timeout_s=120)
    assert run.exit_status == 0, run.errors
    assert run.recorded[m.CLOCK] == 100 // period  # t_0 .. t_99: the state after the last step is not published
    assert_series_equal(run.series, library('rest_to_open', SHORT), atol=1e-9)


@pytest.mark.ros
def test_default_clock_ticks_every_ten_steps(one_process) -> None:
    clocks = decode_topic(read_bag(one_process.bag_path), m.CLOCK)
    stamps = [msg.clock.sec * 10**9 + msg.clock.nanosec for msg in clocks]
    assert stamps == [i * 10_000_000 for i in range(10)]


def test_lookahead_must_cover_the_clock_period(tmp_path: Path) -> None:
    with pytest.raises(TaskError, match=r'lookahead_steps \(9\) must be at least clock_period_steps \(10\)'):
        run_graph('rest_to_open', RunConfig(), tmp_path, lookahead_steps=9, clock_period_steps=10)
    assert not (tmp_path / 'bag').exists()


@pytest.mark.parametrize(('available', 'pair', 'rest'), [({0, 1}, {0}, {1}), ({5, 2, 7}, {2}, {5, 7}), ({3}, {3}, {3})])
def test_cpu_plan_puts_the_lock_step_pair_on_one_cpu(available, pair, rest) -> None:
    plan = cpu_plan(NODE_MODULES, available)
    assert set(plan) == set(NODE_MODULES)
    assert plan['simulator'] == plan['inverse_controller'] == pair
    assert plan['recorder'] == plan['task_streamer'] == rest


@pytest.mark.slow
@pytest.mark.ros
def test_processes_graph_equals_library_loop(processes) -> None:
    assert processes.exit_status == 0, processes.errors
    assert_series_equal(processes.series, library('rest_to_open', SHORT), atol=1e-9)


# --------------------------------------------------------------------------- recording

@pytest.mark.ros
@pytest.mark.parametrize('which', ['one_process', pytest.param('processes', marks=pytest.mark.slow)])
def test_every_published_message_is_in_the_bag(which: str, request: pytest.FixtureRequest) -> None:
    run = request.getfixturevalue(which)
    assert set(run.published) == set(m.GRAPH_TOPICS)
    for topic, count in run.published.items():
        assert run.recorded.get(topic, 0) == count, topic
    assert run.published[m.STATE] == run.published[m.ACTIVATIONS] == 100
    assert run.published[m.TARGET_POSE] == 101
    assert run.published[m.TARGET_FORCES] == 0  # no bite plane: no force target is streamed or awaited


@pytest.mark.ros
def test_bag_reads_back_with_rosbags_and_mcap_ros2(one_process) -> None:
    from mcap_ros2.reader import read_ros2_messages
    from rosbags.highlevel import AnyReader

    with AnyReader([one_process.bag_path]) as reader:
        counts = Counter()
        for connection, _, raw in reader.messages():
            reader.deserialize(raw, connection.msgtype)
            counts[connection.topic] += 1
    assert dict(counts) == one_process.recorded
    stamps = []
    counts = Counter()
    for msg in read_ros2_messages(str(one_process.bag_path / 'bag_0.mcap')):
        counts[msg.channel.topic] += 1
        if msg.channel.topic == m.STATE:
            stamps.append(msg.ros_msg.header.stamp.sec * 10**9 + msg.ros_msg.header.stamp.nanosec)
            assert msg.publish_time_ns == stamps[-1]
    assert dict(counts) == one_process.recorded
    assert stamps == [i * 1_000_000 for i in range(100)]
    metadata = yaml.safe_load((one_process.bag_path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert metadata['message_count'] == sum(one_process.recorded.values())
    qos = {t['topic_metadata']['name']: t['topic_metadata']['offered_qos_profiles']
           for t in metadata['topics_with_message_count']}
    assert qos[m.STATE][0]['durability'] == 'transient_local'
    assert len(qos[m.MARKERS]) == 2  # the dynamic and the static (latched skull) publisher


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


@pytest.mark.slow
@pytest.mark.ros
@pytest.mark.parametrize('writer_too', [False, True])
def test_recorder_killed_with_sigkill_leaves_a_readable_bag(tmp_path: Path, writer_too: bool) -> None:
    """SIGKILL of the recorder: its writer process closes the bag with all it was sent. SIGKILL of
    both: the bag is readable up to its last complete chunk."""
    procs = _start_nodes(tmp_path, {'duration_s': 20.0})
    mcap = tmp_path / 'bag' / 'bag_0.mcap'
    try:
        deadline = time.monotonic() + 90
        while (not mcap.exists() or mcap.stat().st_size < 200_000) and time.monotonic() < deadline:
            time.sleep(0.1)
        (writer,) = _children(procs['recorder'].pid)
        procs['recorder'].kill()
        if writer_too:
            os.kill(writer, signal.SIGKILL)
        procs['recorder'].wait()
        deadline = time.monotonic() + 30
        while Path(f'/proc/{writer}').exists() and time.monotonic() < deadline:  # reparented: reaped by init
            time.sleep(0.05)
    finally:
        _stop(procs)
    assert (tmp_path / 'bag' / 'metadata.yaml').exists() != writer_too
    contents = read_bag(tmp_path / 'bag', allow_truncated=writer_too)
    assert contents.truncated == writer_too
    stamps = [msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec for msg in decode_topic(contents, m.STATE)]
    assert len(stamps) > 100
    assert stamps == [i * 1_000_000 for i in range(len(stamps))]  # a gap-free prefix of the run


SIGINT_SCRIPT = textwrap.dedent("""
    import json, sys
    from pathlib import Path
    from jaw_tasks.core.loop import RunConfig
    from jaw_tasks.ros.graph import run_graph
    run = run_graph('rest_to_open', RunConfig(), Path(sys.argv[1]), task_options={'duration_s': 20.0})
    print(json.dumps({'status': run.exit_status, 'published': run.published, 'recorded': run.recorded}))
""")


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


# --------------------------------------------------------------------------- parameters

def _run_module(module: str, *args: str, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-m', module, '--ros-args', *args], env=node_environment(),
                          capture_output=True, text=True, timeout=timeout)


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
    try:
        for cls, name in ((SimulatorNode, 'simulator'), (InverseControllerNode, 'inverse_controller'),
                          (TaskStreamerNode, 'task_streamer'), (RecorderNode, 'recorder')):
            extra = [Parameter('bag_path', value=str(tmp_path / 'bag'))] if name == 'recorder' else []
            node = cls(context=context, parameter_overrides=extra)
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
            node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


# --------------------------------------------------------------------------- failures

@pytest.mark.ros
def test_controller_failure_is_an_error(tmp_path: Path) -> None:
    config = RunConfig(controller=ControllerConfig(max_target_displacement_m=1e-6))
    run = run_graph('rest_to_open', config, tmp_path, task_options=SHORT, timeout_s=120)
    assert run.exit_status == 1
    assert any('inverse_controller' in e and 'unreachable' in e for e in run.errors), run.errors
    levels = [diag.diagnostics_from_cdr(r.data).level for r in read_bag(run.bag_path).records[m.DIAGNOSTICS]]
    assert levels == [diag.ERROR]


@pytest.mark.ros
@pytest.mark.parametrize('lock_step', [True, False])
def test_missing_answer_times_out_as_an_error(lock_step: bool) -> None:
    """A controller that never answers: the simulator fails after activation_timeout_s (real time: the
    first answer, which starts its wall clock, never comes)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import JointState

    from jaw_tasks.ros.env import StopSignal, make_executor, spin_until
    from jaw_tasks.ros.nodes.simulator import SimulatorNode

    context = Context()
    rclpy.init(context=context)
    try:
        sim = SimulatorNode(context=context, parameter_overrides=[
            Parameter('activation_timeout_s', value=0.3), Parameter('marker_rate_hz', value=0.0),
            Parameter('min_subscribers', value=0), Parameter('lock_step', value=lock_step)])
        silent = Node('silent_controller', context=context)
        silent.create_publisher(JointState, m.ACTIVATIONS, PUBLISHER_QOS)
        executor = make_executor(context=context)
        executor.add_node(sim)
        executor.add_node(silent)
        with StopSignal() as stop:
            start = time.monotonic()
            assert spin_until(executor, lambda: sim.done, stop, timeout_s=30)
        assert 'activation_timeout_s = 0.3' in sim.error and sim.steps == 0
        assert 0.3 <= time.monotonic() - start < 10
        assert sim.published[m.SIM_DIAGNOSTICS] == 1
        executor.shutdown()
        for node in (sim, silent):  # its transient-local /clock must not reach the next test
            node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


@pytest.mark.ros
def test_streamer_sends_nothing_before_its_subscribers_match() -> None:
    """min_subscribers: no target goes out before that many readers matched; then every reader, even a
    volatile one that would miss earlier messages, gets t_0 .. t_{L-1}, and each target once."""
    import rclpy
    from geometry_msgs.msg import PoseStamped
    from rclpy.context import Context
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from jaw_tasks.ros.env import make_executor
    from jaw_tasks.ros.nodes.streamer import TaskStreamerNode

    lookahead = 5
    context = Context()
    rclpy.init(context=context)
    try:
        streamer = TaskStreamerNode(context=context, parameter_overrides=[
            Parameter('min_subscribers', value=2), Parameter('lookahead_steps', value=lookahead)])
        readers = Node('readers', context=context)
        executor = make_executor(context=context)
        executor.add_node(streamer)
        executor.add_node(readers)
        volatile = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        stamps: list[list[int]] = [[], []]

        def subscribe(i: int) -> None:
            readers.create_subscription(PoseStamped, m.TARGET_POSE, lambda data: stamps[i].append(
                m.pose_from_cdr(data)[0]), volatile, raw=True)

        def spin(seconds: float) -> None:
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                executor.spin_once(timeout_sec=0.01)
        subscribe(0)
        spin(0.3)
        assert streamer.published[m.TARGET_POSE] == 0 and stamps[0] == []
        subscribe(1)
        spin(0.3)
        published = streamer.published[m.TARGET_POSE]  # more than L only if some /clock ticked meanwhile
        assert published >= lookahead
        assert stamps[0] == stamps[1] == [k * m.to_ns(streamer.h_s) for k in range(published)]
        executor.shutdown()
        for node in (streamer, readers):
            node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


# --------------------------------------------------------------------------- real time

@pytest.mark.ros
def test_real_time_streamer_paces_targets_on_the_wall_clock(tmp_path: Path) -> None:
    """jaw-lab run --realtime: the streamer releases a target every h of wall time (pace 'wall'),
    /clock ticks every 10 steps, and the graph tracks the task (h = 5 ms, 0.3 s)."""
    run = run_graph('rest_to_open', RunConfig(h_s=0.005), tmp_path, realtime=True, task_options={'duration_s': 0.3},
                    marker_rate_hz=0.0, timeout_s=60)
    assert run.exit_status == 0, run.errors
    assert run.recorded[m.CLOCK] == 6 and run.recorded[m.TARGET_POSE] == 61  # t_0 .. t_60
    contents = read_bag(run.bag_path)
    received = [r.log_time_ns for r in contents.records[m.TARGET_POSE]]
    assert (received[-1] - received[1]) * 1e-9 > 0.2  # spread over the run's wall time, not a burst
    # Speed-independent: never faster than the wall clock (step k is not before step 0 + k h; one h
    # of slack for the first step's own duration), and some steps had fresh answers. How many were
    # late and how well it tracks at speed: bench/bench_graph.py (real-time rows).
    assert run.stepping_time_s >= (run.steps - 2) * 0.005, run.stepping_time_s
    assert 0 <= run.late_steps < run.steps
    assert len(late_step_marks(contents)[0]) == run.late_steps >= run.series['late'].sum()  # each one marked
    assert_moves_towards_the_target(run.series['incisor_m'], run.series['target_incisor_m'])


@pytest.mark.ros
def test_real_time_graph_waits_for_a_streamer_that_lags_at_the_end(tmp_path: Path,
                                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    """Real time, one process: the streamer's last two targets go out 0.3 s late, after the simulator's
    last step; the graph still records them (it gives the streamer STREAMER_GRACE_S), so the bag holds
    every target t_0 .. t_60 and the series every step. (With a grace of 0 it records 59 targets.)"""
    from jaw_tasks.ros.nodes.streamer import TaskStreamerNode

    lag_s = 0.3
    flush = TaskStreamerNode._flush
    held_since: list[float] = []

    def lagging_flush(self: TaskStreamerNode) -> None:
        free = self.n_steps - 2  # samples after t_0 that go out on time
        if self._released > free:
            held_since[:] = held_since or [time.monotonic()]
            if time.monotonic() - held_since[0] < lag_s:
                released, self._released = self._released, free
                try:
                    flush(self)
                finally:
                    self._released = released
                return
        flush(self)
    monkeypatch.setattr(TaskStreamerNode, '_flush', lagging_flush)
    run = run_graph('rest_to_open', RunConfig(h_s=0.005), tmp_path, realtime=True, task_options={'duration_s': 0.3},
                    marker_rate_hz=0.0, timeout_s=60)
    assert run.exit_status == 0, run.errors
    assert run.recorded[m.TARGET_POSE] == run.published[m.TARGET_POSE] == 61
    assert run.steps == 60
    records = read_bag(run.bag_path).records
    # after the simulator's last step (held 0.3 s; the last two steps take 2 h = 10 ms of wall time, so
    # this holds unless the machine stalls for 0.3 s)
    assert records[m.TARGET_POSE][-1].log_time_ns > records[m.MUSCLES][-1].log_time_ns


@pytest.mark.ros
def test_real_time_tracks_a_motion_capture_stream(tmp_path: Path) -> None:
    """Real-time graph driven by our own 'motion capture' publisher of /jaw/target_pose (volatile QoS).

    At h = 5 ms (200 Hz): one process runs the graph at about 1 ms per step, so the wall clock paces it.
    """
    import rclpy
    from geometry_msgs.msg import PoseStamped
    from rclpy.clock import Clock, ClockType
    from rclpy.context import Context
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    from jaw_tasks.ros.env import StopSignal, make_executor, spin_until
    from jaw_tasks.ros.nodes.controller import InverseControllerNode
    from jaw_tasks.ros.nodes.simulator import SimulatorNode

    task = make_task('rest_to_open', duration_s=0.3)
    params = graph_parameters('rest_to_open', task, RunConfig(h_s=0.005), tmp_path / 'bag', realtime=True)
    context = Context()
    rclpy.init(context=context)
    try:
        def overrides(name: str) -> list[Parameter]:
            values = {**params[name], 'marker_rate_hz': 0.0, 'min_subscribers': 1} if name == 'simulator' \
                else params[name]
            return [Parameter(k, value=v) for k, v in values.items()]
        sim = SimulatorNode(context=context, parameter_overrides=overrides('simulator'))
        controller = InverseControllerNode(context=context, parameter_overrides=overrides('inverse_controller'))
        mocap = Node('mocap', context=context)
        pub = mocap.create_publisher(PoseStamped, m.TARGET_POSE, 10)  # default QoS: reliable, volatile
        start = time.monotonic()

        def publish_pose() -> None:  # an rclpy message object, as an external source would publish
            t_s = time.monotonic() - start
            R, p = task.trajectory.pose_at(t_s)
            msg = PoseStamped()
            msg.header.frame_id = m.FRAME_ID
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(m.to_ns(t_s), 10**9)
            msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = p.tolist()
            o = msg.pose.orientation
            o.x, o.y, o.z, o.w = quaternion_xyzw(R).tolist()
            pub.publish(msg)
        mocap.create_timer(1 / 200, publish_pose, clock=Clock(clock_type=ClockType.STEADY_TIME))
        executor = make_executor(context=context)
        for node in (sim, controller, mocap):
            executor.add_node(node)
        with StopSignal() as stop:
            assert spin_until(executor, lambda: sim.done, stop, timeout_s=30)
        assert sim.error is None and controller.error is None
        assert sim.steps == 60
        # Speed-independent (how many are late at speed: bench/bench_graph.py): a step without a late
        # count had an answer to its own state, so answers >= fresh steps >= 1; never faster than the
        # wall clock (one h of slack for the first step's duration).
        answered = controller.published[m.ACTIVATIONS]
        assert 1 <= sim.steps - sim.late_steps <= answered
        assert sim.pacer.stepping_s(time.monotonic()) >= (sim.steps - 2) * 0.005
        incisor_b = sim.model.body_points_m[sim.model.point_index('lower_incisor')]
        state = sim.simulator.state
        start_pose, end_pose = task.trajectory.pose_at(0.0), task.trajectory.pose_at(0.3)
        incisor = state.R @ incisor_b + state.body_origin_m(sim.model.com_body_m)
        assert_moves_towards_the_target(np.array([start_pose[0] @ incisor_b + start_pose[1], incisor]),
                                        np.array([R @ incisor_b + p for R, p in (start_pose, end_pose)]))
        executor.shutdown()
    finally:
        rclpy.try_shutdown(context=context)


def test_environment_is_loopback_only() -> None:
    from jaw_tasks.ros.env import apply_loopback_defaults

    env = {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET', 'ROS_LOCALHOST_ONLY': '1'}
    apply_loopback_defaults(env)
    assert env['FASTDDS_BUILTIN_TRANSPORTS'] == 'SHM' and 'ROS_AUTOMATIC_DISCOVERY_RANGE' not in env
    assert 'ROS_LOCALHOST_ONLY' not in env and env['AMENT_PREFIX_PATH'] == sys.prefix
    opted = {'JAW_LAB_NETWORK_DISCOVERY': '1', 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    apply_loopback_defaults(opted)
    assert opted['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST' and 'FASTDDS_BUILTIN_TRANSPORTS' not in opted
    assert node_environment()['FASTDDS_BUILTIN_TRANSPORTS'] == 'SHM'
    assert math.isfinite(float(os.environ.get('ROS_DOMAIN_ID', '0')))


# --------------------------------------------------------------------------- CDR codec

def _sample_messages():
    """(type, our CDR bytes, the same content as an rclpy message object) for every hot type."""
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    from jaw_sim.rotations import exp_so3
    from jaw_sim.state import JawState

    R, t_ns = exp_so3(np.array([0.1, -0.2, 0.3])), 1_234_567_891
    p, com_b = np.array([1e-3, -2e-3, 3e-3]), np.array([0.01, 0.02, -0.03])
    state = JawState(R, p + R @ com_b, np.array([0.1, 0.2, 0.3]), np.array([-1.0, 2.0, -3.0]), t_ns * 1e-9)
    q = quaternion_xyzw(R).tolist()
    stamp = {'sec': 1, 'nanosec': 234_567_891}
    odom = Odometry()
    odom.header.stamp.sec, odom.header.stamp.nanosec = stamp['sec'], stamp['nanosec']
    odom.header.frame_id, odom.child_frame_id = 'skull', 'jaw'
    pp, oo = odom.pose.pose.position, odom.pose.pose.orientation
    pp.x, pp.y, pp.z = (state.com_m - R @ com_b).tolist()  # what the encoder sends as the body origin
    oo.x, oo.y, oo.z, oo.w = q
    lin, ang = odom.twist.twist.linear, odom.twist.twist.angular
    lin.x, lin.y, lin.z = 0.1, 0.2, 0.3
    ang.x, ang.y, ang.z = -1.0, 2.0, -3.0
    pose = PoseStamped()
    pose.header = odom.header
    pose.pose.orientation = odom.pose.pose.orientation
    pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = p.tolist()
    names = ['RAT', 'LDI', 'RMY']
    joints = JointState(name=names, position=[0.1, 0.2, 0.3], velocity=[math.nan] * 3, effort=[1.0, 2.0, 3.5])
    joints.header = odom.header
    clock = Clock()
    clock.clock.sec, clock.clock.nanosec = stamp['sec'], stamp['nanosec']
    empty = JointState()
    empty.header = odom.header
    return [
        (JointState, m.forces_cdr({}, t_ns), empty),
        (Clock, m.clock_cdr(t_ns), clock),
        (Odometry, m.odometry_cdr(state, com_b, t_ns), odom),
        (PoseStamped, m.pose_cdr(R, p, t_ns), pose),
        (JointState, m.joint_state_cdr(names, t_ns, [0.1, 0.2, 0.3], [math.nan] * 3, [1.0, 2.0, 3.5]), joints),
    ]


@pytest.mark.ros
def test_cdr_bytes_are_those_rmw_fastrtps_publishes() -> None:
    """Our encoding == the bytes a raw subscription receives when rclpy publishes the same message."""
    import rclpy
    from builtin_interfaces.msg import Time
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.context import Context
    from rclpy.node import Node
    from visualization_msgs.msg import MarkerArray

    from jaw_sim.rotations import exp_so3
    from jaw_tasks.ros.env import make_executor
    from jaw_tasks.ros.markers import MarkerBuilder

    diagnostics = diag.diagnostics_cdr('simulator', diag.WARN, 'late', 5, {'steps': 3, 'x': 'y'})
    builder = MarkerBuilder(['RAT', 'LDI'], target_axes_origin_m=[0.01, 0.0, -0.02])
    pose = exp_so3(np.array([0.1, 0.0, -0.05])), np.array([1e-3, 2e-3, -3e-3])
    marker_args = (Time(sec=2, nanosec=7), *pose, np.arange(12.0).reshape(2, 2, 3) * 1e-3, np.array([0.2, 0.9]))
    marker_kwargs = {'target_pose': pose, 'bite_point_m': np.zeros(3), 'bite_direction': np.array([0, 0, -1.0]),
                     'bite_force_N': 30.0}
    markers = (MarkerArray, builder.dynamic_markers_cdr(*marker_args, **marker_kwargs),
               builder.dynamic_markers(*marker_args, **marker_kwargs))
    context = Context()
    rclpy.init(context=context)
    try:
        node = Node('cdr_check', context=context)
        executor = make_executor(context=context)
        executor.add_node(node)
        from rclpy.serialization import deserialize_message
        for i, (cls, ours, sample) in enumerate([*_sample_messages(), (DiagnosticArray, diagnostics, None), markers]):
            obj = sample
            if obj is None:
                obj = deserialize_message(ours, cls)
                assert obj.status[0].level == bytes([diag.WARN]) and obj.status[0].values[1].value == 'y'
            topic = f'/cdr_check/t{i}'
            got: list[bytes] = []
            pub = node.create_publisher(cls, topic, 10)
            node.create_subscription(cls, topic, got.append, 10, raw=True)
            deadline = time.monotonic() + 10
            while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.01)
            pub.publish(obj)
            while not got and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.01)
            assert got and got[0] == ours, cls.__name__
        executor.shutdown()
    finally:
        rclpy.try_shutdown(context=context)


def test_fixed_layout_unpacks_only_its_own_shape() -> None:
    from jaw_tasks.wire.cdr import CdrWriter
    w = CdrWriter()
    t = w.time_slot()
    w.string('skull')
    layout = w.layout(t, [(w.doubles_slot(3), 3)])
    data = layout.pack(1_500_000_007, [1.0, -2.0, 3.5])
    assert layout.unpack(data) == layout.unpack(memoryview(data)) == (1_500_000_007, [(1.0, -2.0, 3.5)])
    assert layout.unpack(data.replace(b'skull', b'jaw\0\0')) is None  # another constant part
    assert layout.unpack(data[:-8]) is None  # another length


def test_cdr_round_trips() -> None:
    for cls, ours, _ in _sample_messages()[1:]:
        assert m.cdr_stamp_ns(f'{cls.__module__.split(".")[0]}/msg/{cls.__name__}', ours) == 1_234_567_891
    _, odom, _ = _sample_messages()[2]
    t_ns, state = m.state_from_cdr(odom, np.array([0.01, 0.02, -0.03]))
    assert t_ns == 1_234_567_891
    np.testing.assert_allclose(state.v_m_s, [0.1, 0.2, 0.3])
    joints = m.joint_state_from_cdr(_sample_messages()[4][1])
    assert joints.names == ['RAT', 'LDI', 'RMY'] and joints.effort.tolist() == [1.0, 2.0, 3.5]
    bite, none = m.forces_cdr({'RBITE': 12.5}, 7), m.forces_cdr({}, 9)
    for likely in ((), ('RBITE',), ('RTMJ', 'RBITE')):  # the fast path, or the general decoder
        assert m.forces_from_cdr(bite, likely) == (7, {'RBITE': 12.5})
        assert m.forces_from_cdr(none, likely) == (9, {})
    d = diag.diagnostics_from_cdr(diag.diagnostics_cdr('n', diag.ERROR, 'bad', 7, {'a': 1}))
    assert (d.t_ns, d.level, d.name, d.message, d.values) == (7, diag.ERROR, 'n', 'bad', {'a': '1'})
    from jaw_tasks.wire.cdr import CdrError
    with pytest.raises(CdrError, match='more bytes expected'):
        m.joint_state_from_cdr(_sample_messages()[4][1][:-3])


@pytest.mark.ros
def test_polled_readers_take_everything_in_arrival_order() -> None:
    """PolledReaders: messages wait in the middleware until taken; take_all merges topics by receive time."""
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node
    from rclpy.qos import QoSProfile
    from sensor_msgs.msg import JointState

    from jaw_tasks.ros.polled import PolledReaders

    context = Context()
    rclpy.init(context=context)
    try:
        owner, source = Node('owner', context=context), Node('source', context=context)
        readers = PolledReaders(owner)
        qos = QoSProfile(depth=50)
        for topic in ('/a', '/b'):
            readers.subscribe(topic, JointState, qos)
        pubs = {topic: source.create_publisher(JointState, topic, qos) for topic in ('/a', '/b')}
        deadline = time.monotonic() + 10
        while any(p.get_subscription_count() < 1 for p in pubs.values()) and time.monotonic() < deadline:
            time.sleep(0.01)
        sent = []
        for i in range(10):
            topic = '/a' if i % 3 else '/b'
            data = m.forces_cdr({'X': float(i)}, i)
            pubs[topic].publish(data)
            sent.append((topic, data))
        deadline = time.monotonic() + 10
        taken: list = []
        while len(taken) < 10 and time.monotonic() < deadline:  # nobody spins: the bytes wait until taken
            taken += readers.take_all()
            time.sleep(0.01)
        assert [(topic, data) for _, topic, data in taken] == sent
        assert [t for t, _, _ in taken] == sorted(t for t, _, _ in taken)
        assert abs(taken[0][0] - time.time_ns()) < 10 * 10**9  # receive times on the system clock
        assert readers.take_all() == [] and readers.take('/a') == []
        readers.destroy()
    finally:
        rclpy.try_shutdown(context=context)


@pytest.mark.ros
def test_batch_dds_threads_demotes_only_the_dds_threads() -> None:
    """Process mode gives the lock-step pair's DDS threads SCHED_BATCH; the node's own threads keep theirs."""
    script = ('import rclpy, sys, time\nrclpy.init()\nfrom rclpy.node import Node\nn = Node("x")\n'
              'print(1, flush=True)\ntime.sleep(60)\n')
    proc = subprocess.Popen([sys.executable, '-c', script], env=node_environment(), stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == '1'
        changed = batch_dds_threads(proc.pid)
        names = {tid: Path(f'/proc/{proc.pid}/task/{tid}/comm').read_text().strip()
                 for tid in map(int, os.listdir(f'/proc/{proc.pid}/task'))}
        assert changed and all(names[tid].startswith('dds.') for tid in changed)
        assert all(os.sched_getscheduler(tid) == os.SCHED_BATCH for tid in changed)
        assert os.sched_getscheduler(proc.pid) == os.SCHED_OTHER  # the Python thread
        assert batch_dds_threads(proc.pid, changed) == {t for t, n in names.items() if n.startswith('dds.')} - changed
    finally:
        proc.kill()
        proc.wait()
    assert batch_dds_threads(proc.pid) == set()  # ended: nothing to do, no error
