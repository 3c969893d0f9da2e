"""The controller's ``target_stream`` parameters: targets from a sampled pose stream (motion capture)."""
from __future__ import annotations

from rclpy.node import Node

from jaw_inverse.errors import ControllerConfigError
from jaw_sim.model import JawModel
from jaw_tasks.core.plausibility import (
    PlausibilityLimits,
    PlausibilityMonitor,
    TargetGuard,
)
from jaw_tasks.core.postures import posture
from jaw_tasks.core.target_stream import StreamTargeting, TargetStream
from jaw_tasks.io.recording import POSE_POINTS
from jaw_tasks.ros.parameters import descriptor


def declare_stream_targeting(node: Node, model: JawModel, h_s: float, lock_step: bool) -> StreamTargeting | None:
    """Declare ``target_stream`` and ``stream.*`` on ``node``; the targeting if ``target_stream`` is true.

    ``stream.point`` is the body point whose position is interpolated between samples and at which
    the frame target's translation is measured; ``stream.rotation_weight_m`` weighs rotation
    against translation (m/rad; 0: the preset's ratio).
    """
    d = node.declare_parameter
    on = d('target_stream', False, descriptor(
        '/jaw/target_pose is a sampled stream at its own rate (motion capture): interpolated per step on SE(3)')).value
    horizon = d('stream.horizon_s', 0.03, descriptor('longest extrapolation past the newest sample, s',
                                                     float_range=(0.0, 1.0))).value
    delay = d('stream.delay_s', 0.0, descriptor('read the stream this much in the past, s',
                                                float_range=(0.0, 1.0))).value
    point = d('stream.point', 'lower_incisor', descriptor('body point interpolated and tracked',
                                                          choices=POSE_POINTS)).value
    weight = d('stream.rotation_weight_m', 0.0, descriptor('rotation against translation, m/rad (0: the preset)',
                                                           float_range=(0.0, 10.0))).value
    action = d('stream.monitor', 'stop', descriptor(
        "plausibility monitor (jaw_tasks.core.plausibility, default limits): 'stop' (ERROR, the controller "
        "stops), 'hold' (keep the last plausible target) or 'off'", choices=('stop', 'hold', 'off'))).value
    if not on:
        return None
    if action not in ('stop', 'hold', 'off'):
        raise ControllerConfigError(f"stream.monitor: {action!r}; allowed 'stop', 'hold', 'off'")
    guard = None
    if action != 'off':
        ip = posture('IP')
        guard = TargetGuard(PlausibilityMonitor(model, ip.R, ip.p_m, PlausibilityLimits(action=action)))
    b = model.body_points_m[model.point_index(point)]
    return StreamTargeting(TargetStream(horizon, delay, b), h_s, lock_step, b, weight or None, guard)
