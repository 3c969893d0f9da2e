"""jaw_tasks.ros.graph in one process: lock-step equality with the library loop, clock, errors, time-outs."""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from jaw_inverse.settings import ControllerConfig
from jaw_tasks.bag.reader import read_bag
from jaw_tasks.core.errors import TaskError
from jaw_tasks.core.loop import RunConfig
from jaw_tasks.core.tasks import make_task
from jaw_tasks.core.timeseries import TimeSeries
from jaw_tasks.ros.graph import (
    run_graph,
)
from jaw_tasks.ros.message_types import decode_topic
from jaw_tasks.ros.qos import PUBLISHER_QOS
from jaw_tasks.wire import diagnostics as diag
from jaw_tasks.wire import messages as m
from tests.support.ros_graph_cases import SHORT, assert_series_equal, library

CLENCH = {'duration_s': 0.1, 'force_ramp_s': 0.05}


#: Columns the graph reproduces to the bit (sent as doubles; the pose goes through the body-origin
#: conversion of the wire format, which rounds at 1e-16).
BIT_IDENTICAL = ('activation', 'twist', 'muscle_tension_N', 'constraint_force_N', 'target_force_N')


def assert_bit_identical(graph: TimeSeries, library: TimeSeries) -> None:
    for column in BIT_IDENTICAL:
        np.testing.assert_array_equal(graph[column], library[column], err_msg=column)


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
    """Lookahead = clock period: the targets of the last step of each period come with the next tick.

    Lock-step equality does not depend on the wall clock: the answer timeout is only a guard against
    a dead controller, as long as the whole run's (the start-up of the nodes on a busy machine counts).
    """
    run = run_graph('rest_to_open', RunConfig(), tmp_path, task_options=SHORT, marker_rate_hz=0.0,
                    clock_period_steps=period, lookahead_steps=period, timeout_s=120, activation_timeout_s=120)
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
