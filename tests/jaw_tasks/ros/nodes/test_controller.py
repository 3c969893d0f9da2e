"""The controller node in real time: the newest state only, and the chase time of the stream's rate.

Newest state: a backlog of 50 states, a stale one, then a new one.

A real :class:`~jaw_tasks.ros.nodes.controller.InverseControllerNode` (real time, a target stream)
and a publisher node in one context. The 50 states (t = 0..49 ms) and a target sample are
published and acknowledged by the controller's reader before the controller is spun at all, so
what it then does is decided by its reader and its logic, not by timing: it answers t = 49 ms,
once, and counts 49 states dropped; a stale state (t = 10 ms) gets no answer; t = 50 ms does.

Chase time: with ``controller.chase_time_s: 0`` the real-time controller answers at the chase time
of the stream's measured interval once it has seen 6 samples (14, 15, 14, 16, 15 ms apart: 15 ms).
"""
from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from functools import lru_cache
from typing import Any, NamedTuple

import pytest

from jaw_sim.model import build_model
from jaw_tasks.core.postures import posture
from jaw_tasks.wire import messages as m
from jaw_tasks.wire.diagnostics import diagnostics_from_cdr

H_NS = 1_000_000


@lru_cache(maxsize=1)
def _rest() -> tuple[Any, Any, Any]:
    model = build_model()
    rest = posture('REST')
    return model, rest, rest.state(model)


def state_cdr(t_ns: int) -> bytes:
    """/jaw/state at REST stamped ``t_ns``."""
    model, _, state = _rest()
    return m.odometry_cdr(state, model.com_body_m, t_ns)


def target_cdr(t_ns: int) -> bytes:
    """A /jaw/target_pose sample at REST stamped ``t_ns``."""
    _, rest, _ = _rest()
    return m.pose_cdr(rest.R, rest.p_m, t_ns)


class Bench(NamedTuple):
    """A real-time stream controller and a source node in one context, with what the source received."""

    controller: Any
    source: Any
    states: Any
    targets: Any
    answers: list[int]
    diagnostics: list[dict[str, str]]


@contextmanager
def real_time_controller() -> Iterator[Bench]:
    """The controller (real time, ``target_stream``, not spun yet) and a source matched to it."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Odometry
    from rclpy.context import Context
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import JointState

    from jaw_tasks.ros.env import make_executor
    from jaw_tasks.ros.nodes.controller import InverseControllerNode
    from jaw_tasks.ros.qos import PUBLISHER_QOS, subscriber_qos

    context = Context()
    rclpy.init(context=context)
    try:
        controller = InverseControllerNode(context=context, parameter_overrides=[
            Parameter('lock_step', value=False), Parameter('target_stream', value=True)])
        source = Node('test_source', context=context)
        bench = Bench(controller, source, source.create_publisher(Odometry, m.STATE, PUBLISHER_QOS),
                      source.create_publisher(PoseStamped, m.TARGET_POSE, PUBLISHER_QOS), [], [])
        source.create_subscription(JointState, m.ACTIVATIONS, lambda d: bench.answers.append(m.cdr_stamp_ns(
            'sensor_msgs/msg/JointState', d)), subscriber_qos(False), raw=True)
        source.create_subscription(DiagnosticArray, m.DIAGNOSTICS, lambda d: bench.diagnostics.append(
            diagnostics_from_cdr(d).values), subscriber_qos(False), raw=True)
        executor = make_executor(context=context)
        executor.add_node(source)
        while bench.states.get_subscription_count() < 1 or bench.targets.get_subscription_count() < 1:
            executor.spin_once(timeout_sec=0.01)
        executor.remove_node(source)
        yield bench
        controller.destroy_node()
        source.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


@pytest.mark.ros
def test_a_backlog_of_states_is_answered_by_the_newest_and_the_others_are_counted_dropped() -> None:
    from jaw_tasks.ros.env import make_executor, wait_for_acks

    with real_time_controller() as bench:
        controller, answers, diagnostics = bench.controller, bench.answers, bench.diagnostics
        source_exec = make_executor(context=controller.context)
        controller_exec = make_executor(context=controller.context)
        source_exec.add_node(bench.source)

        def spin_until(condition, what: str) -> None:
            for _ in range(2000):  # 2000 rounds of up to 10 ms: generous under any load, never a pass by timing
                if condition():
                    return
                controller_exec.spin_once(timeout_sec=0.005)
                source_exec.spin_once(timeout_sec=0.005)
            raise AssertionError(f'no {what}')

        def publish_states(stamps: range) -> None:
            for k in stamps:
                bench.states.publish(state_cdr(k * H_NS))
            assert wait_for_acks([bench.states, bench.targets], timeout_s=30.0)  # in the reader before it spins

        bench.targets.publish(target_cdr(0))
        publish_states(range(50))
        controller_exec.add_node(controller)
        spin_until(lambda: answers and diagnostics, 'answer to the backlog')
        for _ in range(20):  # anything still queued would be answered now
            controller_exec.spin_once(timeout_sec=0.005)
            source_exec.spin_once(timeout_sec=0.005)
        assert answers == [49 * H_NS]
        assert controller.answers.answered_states == 1 and controller.answers.dropped_states == 49
        assert diagnostics[-1]['states_sent'] == '50' and diagnostics[-1]['states_dropped'] == '49'
        assert float(diagnostics[-1]['answer_rate']) == 1 / 50
        publish_states(range(10, 11))  # stale: older than the one answered
        spin_until(lambda: controller.answers.stale_states == 1, 'stale state taken')
        publish_states(range(50, 51))
        spin_until(lambda: len(answers) == 2, 'answer to the new state')
        assert answers == [49 * H_NS, 50 * H_NS] and controller.answers.stale_states == 1
        assert controller.answers.sent_states == 51 and controller.answers.answered_states == 2


@pytest.mark.ros
def test_the_real_time_chase_time_becomes_the_streams_measured_interval() -> None:
    from jaw_tasks.ros.env import make_executor, wait_for_acks

    with real_time_controller() as bench:
        executor = make_executor(context=bench.controller.context)
        executor.add_node(bench.source)
        executor.add_node(bench.controller)
        for k, t_ms in enumerate((0, 14, 29, 43, 59, 74)):
            bench.targets.publish(target_cdr(t_ms * H_NS))
            assert wait_for_acks([bench.targets], timeout_s=30.0)
            bench.states.publish(state_cdr(t_ms * H_NS))
            for _ in range(2000):  # until the answer's diagnostics are back (a condition, not a delay)
                if len(bench.diagnostics) > k:
                    break
                executor.spin_once(timeout_sec=0.01)
        chase = [float(d['chase_time_s']) for d in bench.diagnostics]
        assert chase == pytest.approx([1e-3] * 5 + [0.015], abs=1e-12)
        controller = bench.controller
        assert controller.stream.stream.interval_s == controller.controller.config.chase_time_s
        assert controller.controller.config.chase_time_s == pytest.approx(0.015, abs=1e-12)
