"""Issue 17, part 2: a real-time graph survives bad frames on /jaw/target_pose, and ends on a long run of them.

The simulator (with markers, which draw the latest target) and the controller run in one process
with our own 'motion capture' publisher, as in test_ros_graph's real-time test; the publisher
mixes glitches into a good stream: NaN position, zero quaternion, a pose 1 m away, another
frame id and bytes that are no PoseStamped.
"""
from __future__ import annotations

import math
import re
import time
from pathlib import Path

import numpy as np
import pytest

from jaw_sim.rotations import quaternion_xyzw
from jaw_tasks.core.loop import RunConfig
from jaw_tasks.core.tasks import make_task
from jaw_tasks.ros.graph import graph_parameters
from jaw_tasks.wire import messages as m
from jaw_tasks.wire.cdr import CdrWriter
from jaw_tasks.wire.diagnostics import WARN, diagnostics_from_cdr


def pose_bytes(p_m, q_xyzw, t_ns: int, frame_id: str = m.FRAME_ID) -> bytes:
    w = CdrWriter()
    w.time(t_ns)
    w.string(frame_id)
    w.doubles([*p_m, *q_xyzw], sequence=False)
    return w.bytes()


def glitch(kind: int, p_m: np.ndarray, q: np.ndarray, t_ns: int) -> bytes:
    """One bad frame of five kinds."""
    return [pose_bytes([math.nan, *p_m[1:]], q, t_ns), pose_bytes(p_m, [0.0, 0.0, 0.0, 0.0], t_ns),
            pose_bytes(p_m + [1.0, 0.0, 0.0], q, t_ns), pose_bytes(p_m, q, t_ns, 'world'),
            b'\x00\x01\x00\x00garbage'][kind % 5]


def run_with_mocap(tmp_path: Path, bad_from_frame: int | None, every: int, controller_extra: dict) -> tuple:
    """Run rest_to_open in real time (h = 5 ms, 0.3 s) with a mocap stream; every ``every``-th frame is bad."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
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
        sim_params = {**params['simulator'], 'marker_rate_hz': 50.0, 'min_subscribers': 1}
        sim = SimulatorNode(context=context, parameter_overrides=[Parameter(k, value=v) for k, v in sim_params.items()])
        controller = InverseControllerNode(context=context, parameter_overrides=[
            Parameter(k, value=v) for k, v in {**params['inverse_controller'], **controller_extra}.items()])
        mocap = Node('mocap', context=context)
        pub = mocap.create_publisher(PoseStamped, m.TARGET_POSE, 10)
        start = time.monotonic()
        frames = [0, 0]  # published, bad

        def publish_pose() -> None:
            t_s = time.monotonic() - start
            R, p = task.trajectory.pose_at(t_s)
            q, t_ns = quaternion_xyzw(R), m.to_ns(t_s)
            i = frames[0]
            frames[0] += 1
            bad = (bad_from_frame is not None and i >= bad_from_frame) or (every and i % every == every - 1)
            frames[1] += bad
            pub.publish(glitch(frames[1], p, q, t_ns) if bad else pose_bytes(p, q, t_ns))
        mocap.create_timer(1 / 400, publish_pose, clock=Clock(clock_type=ClockType.STEADY_TIME))
        diagnostics: list[bytes] = []
        mocap.create_subscription(DiagnosticArray, m.DIAGNOSTICS, diagnostics.append, 100, raw=True)
        executor = make_executor(context=context)
        for node in (sim, controller, mocap):
            executor.add_node(node)
        with StopSignal() as stop:
            spin_until(executor, lambda: sim.done or controller.error is not None, stop, timeout_s=30)
        spin_until(executor, lambda: False, stop, timeout_s=0.2)  # the last diagnostics arrive
        result = (sim.error, controller.error, sim.steps, controller.rejected_frames, frames[1], sim.simulator.state,
                  sim.late_steps, [diagnostics_from_cdr(d) for d in diagnostics])
        for node in (sim, controller, mocap):
            node.destroy_node()
        executor.shutdown()
        return task, sim.model, result
    finally:
        rclpy.try_shutdown(context=context)


@pytest.mark.ros
def test_glitches_are_rejected_counted_and_the_run_goes_on(tmp_path: Path) -> None:
    task, model, (sim_error, controller_error, steps, rejected, bad, state, late, diagnostics) = run_with_mocap(
        tmp_path, None, 3, {})
    assert sim_error is None and controller_error is None
    assert steps == 60
    assert bad >= 5 and 3 <= rejected <= bad  # bad frames rejected, no good one (some bad ones are never taken)
    assert diagnostics[-1].values['rejected_frames'] == str(rejected)  # counted where the bag records it
    warned = [d for d in diagnostics if d.level == WARN and 'rejection' in d.values]
    assert warned and all(d.message == 'optimal' for d in warned)  # the QP status stays the message
    incisor_b = model.body_points_m[model.point_index('lower_incisor')]
    R_t, p_t = task.trajectory.pose_at(0.3)
    error_m = np.linalg.norm(state.R @ incisor_b + state.body_origin_m(model.com_body_m) - (R_t @ incisor_b + p_t))
    assert np.isfinite(error_m)
    if late < 30:  # on a loaded machine most steps are late (they hold activations): tracking says nothing then
        assert error_m < 2e-3, f'{late} late steps'  # still tracks the good frames


@pytest.mark.ros
@pytest.mark.parametrize('limit', [5])
def test_a_long_run_of_bad_frames_ends_the_run(tmp_path: Path, limit: int) -> None:
    _, _, (_, controller_error, steps, rejected, *_) = run_with_mocap(tmp_path, 10, 0, {'max_bad_target_frames': limit})
    assert controller_error is not None and f'bad frames in a row on {m.TARGET_POSE}' in controller_error
    assert f'max_bad_target_frames = {limit}' in controller_error
    assert rejected >= limit + 1
    # the run ends on the frame that broke the limit, well inside the 0.3 s task (the simulator may still
    # step on held activations until the graph stops it: how many steps that is depends on the machine)
    failed_at_s = float(re.search(r'at t = ([0-9.]+) s: ', controller_error.rsplit('last: ', 1)[1]).group(1))
    assert failed_at_s < 0.3 and steps <= 60
