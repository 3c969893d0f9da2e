"""jaw_tasks.ros.graph in real time: wall-clock pacing, lagging streamers, a motion-capture stream."""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from jaw_sim.rotations import quaternion_xyzw
from jaw_tasks.analysis.series import late_step_marks
from jaw_tasks.bag.reader import read_bag
from jaw_tasks.core.loop import RunConfig
from jaw_tasks.core.tasks import make_task
from jaw_tasks.ros.graph import (
    graph_parameters,
    run_graph,
)
from jaw_tasks.wire import messages as m


def assert_moves_towards_the_target(incisor_m: np.ndarray, target_m: np.ndarray) -> None:
    """The last incisor position (rows: time) is nearer its target than the start is, by half at least.

    A bound that holds however late the steps are on a loaded machine (late steps hold activations
    the QP computed for the target), and fails for a graph that does not track (e.g. no activations
    reach the simulator: the jaw stays near rest, and the error stays the target's displacement).
    """
    moved_m = np.linalg.norm(target_m[-1] - target_m[0])
    error_m = np.linalg.norm(incisor_m[-1] - target_m[-1])
    assert moved_m > 5e-3 and error_m < 0.5 * moved_m, (error_m, moved_m)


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
