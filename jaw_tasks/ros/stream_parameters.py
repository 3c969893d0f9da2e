"""The controller's ``target_stream`` parameters: targets from a sampled pose stream (motion capture)."""
from __future__ import annotations

import dataclasses
from typing import Any

from jaw_sim.config import check_choice, check_range
from jaw_sim.model import JawModel
from jaw_tasks.core.errors import TaskError
from jaw_tasks.core.latency import AnswerAhead
from jaw_tasks.core.plausibility import (
    PlausibilityLimits,
    PlausibilityMonitor,
    TargetGuard,
)
from jaw_tasks.core.postures import posture
from jaw_tasks.core.target_stream import StreamTargeting, TargetStream
from jaw_tasks.ros.node_settings import MEASURED_DELAY, MONITOR_ACTIONS, StreamSettings
from jaw_tasks.ros.nodes.base import GraphNodeBase

#: The monitor's limits (fields of PlausibilityLimits besides its action): ``stream.monitor_<name>``.
LIMIT_NAMES = tuple(f.name for f in dataclasses.fields(PlausibilityLimits) if f.name != 'action')


def declare_stream_targeting(node: GraphNodeBase, model: JawModel, h_s: float, lock_step: bool,
                             on: bool) -> tuple[StreamTargeting | None, AnswerAhead | None]:
    """Declare ``stream.*`` on ``node``; the targeting if ``on`` (the controller's ``target_stream``).

    Also the latency compensation (``stream.compensate_latency``; None if off, not ``on`` or with
    nothing to compensate: no known delay, no measured lag): which
    step each answer is for, ``stream.actuation_delay_steps`` plus, in real time with
    ``stream.measure_latency``, the measured lag.

    The parameters are the fields of :class:`~jaw_tasks.ros.node_settings.StreamSettings`.

    ``stream.monitor`` and ``stream.monitor_<limit>`` set the plausibility monitor
    (:func:`monitor_limits`).

    ``stream.point`` is the body point whose position is interpolated between samples and at which
    the frame target's translation is measured; ``stream.rotation_weight_m`` weighs rotation
    against translation (m/rad; 0: the preset's ratio).

    ``stream.delay_s`` and ``stream.blend_s`` (:class:`~jaw_tasks.core.target_stream.TargetStream`):
    the default delay (:data:`~jaw_tasks.ros.node_settings.MEASURED_DELAY`) is the measured sample
    interval in real time and 0 in lock-step; the blend applies in real time only (lock-step never
    extrapolates, and stays the library loop's bit for bit).

    Raises
    ------
    ConfigError
        ``stream.monitor`` or ``stream.point`` is not one of its choices, a limit is not > 0, or
        ``stream.delay_s`` is neither -1 nor in [0, 1].
    """
    s = node.declare_settings(StreamSettings, 'stream')  # refuses a monitor or point not among the choices
    delay = stream_delay_s(s.delay_s, lock_step)
    if not on:
        return None, None
    guard = None
    if s.monitor != 'off':
        ip = posture('IP')
        guard = TargetGuard(PlausibilityMonitor(model, ip.R, ip.p_m, monitor_limits(s)))
    b = model.body_points_m[model.point_index(s.point)]
    measure = s.measure_latency and not lock_step
    ahead = (AnswerAhead(model, h_s, delay_steps=s.actuation_delay_steps, measure=measure, wait_s=s.step_wait_s)
             if s.compensate_latency and (s.actuation_delay_steps or measure) else None)
    stream = TargetStream(s.horizon_s, delay, b, blend_s=0.0 if lock_step else s.blend_s)
    return StreamTargeting(stream, h_s, lock_step, b, s.rotation_weight_m or None, guard), ahead


def stream_delay_s(delay_s: float, lock_step: bool) -> float | None:
    """The :class:`~jaw_tasks.core.target_stream.TargetStream` delay of ``stream.delay_s`` (None: measured).

    Raises
    ------
    ConfigError
        Neither :data:`~jaw_tasks.ros.node_settings.MEASURED_DELAY` (-1) nor in [0, 1] s.
    """
    if delay_s == MEASURED_DELAY:
        return 0.0 if lock_step else None
    return check_range('stream.delay_s (-1: one measured sample interval)', delay_s, 0.0, 1.0)


def monitor_limits(settings: StreamSettings) -> PlausibilityLimits:
    """The monitor's limits from ``stream.monitor_<limit>`` and its action from ``stream.monitor`` (not 'off')."""
    return PlausibilityLimits(action=settings.monitor, **{name: getattr(settings, f'monitor_{name}')
                                                          for name in LIMIT_NAMES})


def checked_monitor_limits(action: str, limits: dict[str, float]) -> dict[str, float]:
    """The controller parameters ``stream.monitor_<name>`` of ``limits``, checked as the node will check them.

    Raises
    ------
    TaskError
        A name that is not a limit of :class:`~jaw_tasks.core.plausibility.PlausibilityLimits`.
    ConfigError
        ``action`` not 'stop', 'hold' or 'off', or a value that is not > 0 (the message names the limit).
    """
    if unknown := sorted(set(limits) - set(LIMIT_NAMES)):
        raise TaskError(f'monitor limit(s) {unknown}: not among {list(LIMIT_NAMES)}')
    check_choice('monitor', action, MONITOR_ACTIONS)
    values: dict[str, Any] = {k: float(v) for k, v in limits.items()}
    PlausibilityLimits(**values)  # each > 0, named if not
    return {f'stream.monitor_{k}': v for k, v in values.items()}
