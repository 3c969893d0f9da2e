"""The library loop driven by a sampled pose stream, with real-time faults injected deterministically.

:class:`StreamTask` is a task whose frame target comes from a :class:`~jaw_tasks.core.target_stream.TargetStream`
(measured at a stated body point, rotation weighed by an explicit factor). :func:`run_stream` runs
it like :func:`jaw_tasks.core.loop.run_task`, and can replay a pattern of late answers as the
real-time graph produces them: at a late step the simulator applies the newest answer that has
arrived, the one to the previous state (:class:`jaw_tasks.ros.nodes.simulator.SimulatorNode`
keeps the last activations received), or a fixed delay between every answer and its application
(``delay_steps``, as the simulator node's ``actuation_delay_steps``). With ``compensate_latency``
the controller answers for the step at which its activations will be applied (after a late step:
the next one; with a fixed delay: ``delay_steps`` ahead): it predicts that state with its own
model and the activations in effect (:class:`jaw_tasks.core.latency.LatencyCompensator`) and
tracks that step's target. :func:`burst_pattern` makes such patterns.

With ``feed``, the samples arrive as in real time instead of being there from the start: each is
added to the task's stream when the simulation reaches its stamp plus ``arrival_latency_s`` (the
first one at the start, as the graph's controller waits for it), so the controller extrapolates
past the newest sample, or reads the stream a delay in the past, and blends a late sample's
correction in, as the real-time controller node does (:class:`~jaw_tasks.core.target_stream.TargetStream`).
"""
from __future__ import annotations

from collections import Counter, deque
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from jaw_inverse.errors import InverseError
from jaw_inverse.targets import StepTarget
from jaw_sim.config import check_range
from jaw_sim.model import ModelConfig
from jaw_tasks.core.latency import ActuationDelay, LatencyCompensator
from jaw_tasks.core.loop import Run, RunConfig
from jaw_tasks.core.plausibility import (
    PlausibilityLimits,
    PlausibilityMonitor,
    TargetGuard,
)
from jaw_tasks.core.postures import Posture, posture
from jaw_tasks.core.target_stream import TargetStream
from jaw_tasks.core.timeseries import TimeSeries

Array = NDArray[np.float64]


@dataclass
class StreamTask:
    """A movement whose frame target is a sampled stream (duck-types :class:`jaw_tasks.core.tasks.Task`).

    Parameters
    ----------
    name : str
        Name of the run.
    start : Posture
        Initial posture (at rest).
    stream : TargetStream
        The samples (body-frame origin pose in the skull frame).
    duration_s : float
        Length of the run, s.
    frame_point_m : (3,), optional
        Body point at which the target's translation is measured (:class:`jaw_inverse.targets.StepTarget`).
    rotation_weight_m : float, optional
        Rotation against translation, m/rad (:class:`jaw_inverse.targets.StepTarget`).
    """

    name: str
    start: Posture
    stream: TargetStream
    duration_s: float
    frame_point_m: Array | None = None
    rotation_weight_m: float | None = None
    bite_force_N: float = 0.0
    is_clench: bool = False

    def model_config(self, base: ModelConfig) -> ModelConfig:
        """The model unchanged (no bite plane)."""
        return base

    def n_steps(self, h_s: float) -> int:
        """Number of steps of the run at step ``h_s``."""
        return round(self.duration_s / h_s)

    def target(self, t_s: float, h_s: float, count: bool = True) -> StepTarget:
        """Controller target for the step ``[t_s, t_s + h_s]`` (counts the stream event unless told not to)."""
        return StepTarget(frame=self.stream.frame_target(t_s, h_s, count), frame_point_m=self.frame_point_m,
                          rotation_weight_m=self.rotation_weight_m)


@dataclass
class StreamReport:
    """What happened in a stream run: stream events, late steps, monitor violations, why it ended."""

    stream_events: Counter[str]
    late_steps: int
    compensated_steps: int
    monitor_counts: Counter[str] = field(default_factory=Counter)
    held_target_steps: int = 0
    error: str | None = None


def burst_pattern(n_steps: int, late_fraction: float = 0.2, max_burst: int = 32, seed: int = 0) -> NDArray[np.bool_]:
    """A deterministic pattern of late steps: bursts of 1..``max_burst`` steps, ``late_fraction`` of all steps.

    Burst lengths are drawn uniformly (seeded), gaps so that the late fraction comes out as asked;
    the first step is never late.
    """
    check_range('late_fraction', late_fraction, 0.0, 0.9)
    rng = np.random.default_rng(seed)
    late = np.zeros(n_steps, dtype=bool)
    mean_burst = (1 + max_burst) / 2
    mean_gap = mean_burst * (1 - late_fraction) / max(late_fraction, 1e-9)
    i = 1 + int(rng.integers(0, max(int(mean_gap), 1)))
    while i < n_steps:
        burst = int(rng.integers(1, max_burst + 1))
        late[i:i + burst] = True
        i += burst + int(rng.integers(1, max(int(2 * mean_gap), 2)))
    return late


def run_stream(task: StreamTask, config: RunConfig | None = None, *, late: NDArray[np.bool_] | None = None,
               compensate_latency: bool = False, delay_steps: int = 0,
               limits: PlausibilityLimits | None = None, feed: Sequence[tuple[float, Array, Array]] | None = None,
               arrival_latency_s: float = 0.0) -> tuple[TimeSeries, StreamReport]:
    """Run ``task`` in the library, with late answers at the steps flagged in ``late``.

    Parameters
    ----------
    task : StreamTask
        What to track.
    config : RunConfig, optional
        Step, models and controller settings (choose ``controller.chase_time_s`` for the stream rate).
    late : (n_steps,) bool, optional
        Steps whose answer comes too late (see the module docstring).
    compensate_latency : bool
        Answer for the step at which the activations will be applied (see the module docstring).
    delay_steps : int
        Fixed delay between each answer and its application, steps (0: none; not with ``late``).
    limits : PlausibilityLimits, optional
        Monitor limits (default limits if None); ``action='stop'`` ends the run with ``report.error``.
    feed : sequence of (t_s, R, p_m), optional
        Samples that arrive during the run (in time order) into ``task.stream``, which then starts
        empty (see the module docstring).
    arrival_latency_s : float
        With ``feed``: a sample arrives this long after its stamp, s.

    Returns
    -------
    series : TimeSeries
        One row per step run.
    report : StreamReport
    """
    run = Run(task, config or RunConfig())  # type: ignore[arg-type]
    h = run.config.h_s
    n = task.n_steps(h)
    late = np.zeros(n, dtype=bool) if late is None else np.asarray(late, dtype=bool)
    if late.shape != (n,):
        raise ValueError(f'late: expected shape {(n,)}, got {late.shape}')
    delay = ActuationDelay(delay_steps, np.zeros(run.model.n_activations))
    if delay.steps and late.any():
        raise ValueError('late and delay_steps: give one of them')
    ip = posture('IP')
    monitor = PlausibilityMonitor(run.model, ip.R, ip.p_m, limits)
    guard = TargetGuard(monitor)
    compensator = LatencyCompensator(run.controller.model, h, fused=run.config.kernel != 'reference')
    com_b = run.model.com_body_m
    report = StreamReport(task.stream.counts, int(late.sum()), 0, monitor.counts)
    delivered = np.zeros(run.model.n_activations)
    arriving = deque(feed or ())
    check_range('arrival_latency_s', arrival_latency_s, 0.0, 1.0)
    for i in range(n):
        state = run.simulator.state
        while arriving and (not len(task.stream) or arriving[0][0] + arrival_latency_s <= state.t_s + 1e-12):
            task.stream.add(*arriving.popleft())
        target, violation, stop = guard.check(state, task.target(state.t_s, h))
        report.held_target_steps = guard.held_steps
        if stop and violation is not None:  # the guard stops only on a violation
            report.error = violation.message()
            break
        holding = violation is not None
        seen = state.as_received(com_b)
        in_effect = (delay.pending if delay.steps else [delivered] if i > 0 and late[i - 1] else []
                     ) if compensate_latency else []
        try:
            if in_effect:
                ahead = target if holding else task.target(state.t_s + len(in_effect) * h, h, count=False)
                control = run.controller.compute(compensator.predict(seen, in_effect), ahead)
            else:
                control = run.controller.compute(seen, target)
        except InverseError as err:  # a refused target or a failed solve ends the run, reported
            report.error = f't = {state.t_s:.3f} s: {err}'
            break
        applied = delay.push(control.activations) if delay.steps else delivered if late[i] else control.activations
        record = run.simulator.step(applied)
        delivered = control.activations
        run.record(record, control, target, late=bool(late[i]))
    report.compensated_steps = compensator.compensated_steps
    return run.builder.build(), report
