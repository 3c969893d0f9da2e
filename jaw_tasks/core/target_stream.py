"""A sampled pose stream (motion capture) turned into per-step controller targets.

Trackers deliver poses at 50-250 Hz; the controller steps at ``h`` (1 kHz). Holding each sample
for ~15 steps asks for the whole 15 ms jump within one step (saturated muscles, activations 0 -> 1
in a step). :class:`TargetStream` instead reads the stream between samples on SE(3): the position
linearly and the rotation along the geodesic ``R(s) = exp(s log(R1 R0^T)) R0``; the frame target of
a step is the interpolant at ``t`` with its finite-difference velocity over the step (the
velocity feed-forward of the interpolant, as :mod:`jaw_inverse.targets` builds trajectory
targets). Past the last sample it extrapolates at the last segment's velocity for at most
``horizon_s``, then holds the pose reached there. Each step's case is counted (:data:`EVENTS`).

Which body point moves on the straight line is a choice (``point_m``): the body-frame origin lies
far from the joint, so between samples of a hinge rotation a straight origin path moves the
condyle off the joint; interpolating the condyle's (or the incisor's) position does not.

``delay_s`` reads the stream that much in the past: a live stream's newest sample is older than
now, so a delay of about one sample interval turns extrapolation into interpolation at the cost
of that delay in tracking. ``delay_s=None`` measures it: the median of the stream's first
:data:`MEASURED_INTERVALS` sample intervals (:attr:`TargetStream.interval_s`; 15 ms for a 67 Hz
stream), the median of those seen so far until then.

``blend_s`` (> 0) makes the targets :meth:`~TargetStream.frame_target` serves continuous when a
new sample (or a new delay) changes the reading: the pose served then is kept, and the
difference to the new reading (rotation vector and position of ``point_m``) is blended out
linearly over ``blend_s``. So a sample that arrives after the stream was extrapolated corrects the
target over ``blend_s``, not within one step. A stream whose samples are all there before it is
read (the library loop, lock-step) never changes its reading, and is served exactly as read.
Positions are of the body-frame origin in the skull frame, m.
"""
from __future__ import annotations

import bisect
from collections import Counter
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from jaw_inverse.targets import FrameTarget, StepTarget, frame_target_between
from jaw_sim.config import check_range
from jaw_sim.rotations import exp_so3, log_so3, through_quaternion
from jaw_sim.state import JawState
from jaw_tasks.core.errors import TaskError
from jaw_tasks.core.plausibility import PlausibilityError, TargetGuard, Violation

Array = NDArray[np.float64]

#: What a step's target came from: between two samples, past the last (within the horizon),
#: held after the horizon, or held at the first sample before the stream began.
EVENTS = ('interpolated', 'extrapolated', 'held', 'before_first')
#: Sample intervals whose median is the stream's measured interval (``delay_s=None``).
MEASURED_INTERVALS = 5


class StreamPose(NamedTuple):
    """The stream read at one time: pose (``x_world = R x_body + p_m``) and which case it was."""

    R: Array
    p_m: Array
    event: str


class TargetStream:
    """Pose samples in time order, read at any time (see the module docstring).

    Parameters
    ----------
    horizon_s : float
        Longest extrapolation past the newest sample, s; later the pose is held.
    delay_s : float or None
        The stream is read at ``t - delay_s``, s; None: one sample interval, measured (module doc).
    point_m : (3,), optional
        Body point (body frame, m) whose position is interpolated linearly (default: the origin).
    blend_s : float
        Time over which a change of the reading is blended out, s (0: none; module doc).
    """

    def __init__(self, horizon_s: float = 0.03, delay_s: float | None = 0.0, point_m: Array | None = None,
                 blend_s: float = 0.0) -> None:
        self.horizon_s = check_range('horizon_s', horizon_s, 0.0, 1.0)
        #: The delay is the measured sample interval.
        self.measures_delay = delay_s is None
        self.delay_s = 0.0 if delay_s is None else check_range('delay_s', delay_s, 0.0, 1.0)
        self.blend_s = check_range('blend_s', blend_s, 0.0, 1.0)
        self.point_m = np.zeros(3) if point_m is None else np.asarray(point_m, dtype=float)
        self._intervals: list[float] = []  # the first MEASURED_INTERVALS sample intervals, s
        self._interval_s: float | None = None  # their median once all are there (it never changes then)
        self._reading: tuple[float, float] | None = None  # (newest stamp, delay) of the last frame target
        self._offset: tuple[float, Array, Array] | None = None  # blend start, rotation vector, position (m)
        self._t: list[float] = []
        self._R: list[Array] = []
        self._x: list[Array] = []  # positions of point_m
        self._log: list[Array] = []  # log(R_{k+1} R_k^T) of each segment
        #: Steps per :data:`EVENTS` case, and ``'dropouts'`` (samples without a pose) and
        #: ``'out_of_order'`` (samples not newer than the newest, ignored).
        self.counts: Counter[str] = Counter()
        #: The case of the latest :meth:`frame_target`.
        self.last_event = ''

    def __len__(self) -> int:
        return len(self._t)

    @property
    def newest_s(self) -> float | None:
        """Time of the newest sample, s (None before the first)."""
        return self._t[-1] if self._t else None

    def add(self, t_s: float, R: Array, p_m: Array) -> bool:
        """Append a sample; a NaN pose counts as a dropout, one not newer than the newest as out of order.

        Returns True if the sample was kept.
        """
        R, p_m = np.asarray(R, dtype=float), np.asarray(p_m, dtype=float)
        if not (np.isfinite(R).all() and np.isfinite(p_m).all()):
            self.counts['dropouts'] += 1
            return False
        if self._t and t_s <= self._t[-1]:
            self.counts['out_of_order'] += 1
            return False
        if R.shape != (3, 3) or p_m.shape != (3,):
            raise TaskError(f'target stream: pose shapes must be (3, 3) and (3,), got {R.shape}, {p_m.shape}')
        R = through_quaternion(R)  # orthonormal, as it crosses a pose message
        if self._t:
            self._log.append(log_so3(R @ self._R[-1].T))
            if len(self._intervals) < MEASURED_INTERVALS:
                self._intervals.append(float(t_s) - self._t[-1])
                if len(self._intervals) == MEASURED_INTERVALS:
                    self._interval_s = float(np.median(self._intervals))
                if self.measures_delay:
                    self.delay_s = float(np.median(self._intervals))
        self._t.append(float(t_s))
        self._R.append(R)
        self._x.append(R @ self.point_m + p_m)
        return True

    @property
    def interval_s(self) -> float | None:
        """The stream's sample interval: the median of its first :data:`MEASURED_INTERVALS`, s (None until then).

        Computed once, when the last of them arrives (a per-step median cost the controller node ~20 µs a step).
        """
        return self._interval_s

    def pose_at(self, t_s: float) -> StreamPose:
        """The stream at ``t_s - delay_s`` (without counting; never blended)."""
        if not self._t:
            raise TaskError('target stream: no sample yet')
        R, x, event = self._read(t_s - self.delay_s, len(self._t))
        return StreamPose(R, x - R @ self.point_m, event)

    def _read(self, t: float, n: int) -> tuple[Array, Array, str]:
        """Rotation, position of ``point_m`` (m) and case at ``t`` from the first ``n`` samples."""
        k = bisect.bisect_right(self._t, t, 0, n) - 1
        if k < 0:
            return self._R[0], self._x[0], 'before_first'
        if k < n - 1:
            s = (t - self._t[k]) / (self._t[k + 1] - self._t[k])
            R = exp_so3(s * self._log[k]) @ self._R[k]
            return R, self._x[k] + s * (self._x[k + 1] - self._x[k]), 'interpolated'
        if n == 1:
            return self._R[0], self._x[0], 'held'
        ahead = t - self._t[n - 1]
        s = min(ahead, self.horizon_s) / (self._t[n - 1] - self._t[n - 2])
        return (exp_so3(s * self._log[n - 2]) @ self._R[n - 1], self._x[n - 1] + s * (self._x[n - 1] - self._x[n - 2]),
                'extrapolated' if ahead <= self.horizon_s else 'held')

    def _served(self, t_s: float) -> tuple[Array, Array, str]:
        """The reading at ``t_s`` with the blend offset in effect (rotation, position of ``point_m``, case)."""
        R, x, event = self._read(t_s - self.delay_s, len(self._t))
        if self._offset is None:
            return R, x, event
        start, rotation, shift = self._offset
        w = max(0.0, 1.0 - (t_s - start) / self.blend_s)
        return exp_so3(w * rotation) @ R, x + w * shift, event

    def _blend_change(self, t_s: float) -> None:
        """Start a blend at ``t_s`` if the reading changed since the last frame target (new sample or delay)."""
        reading = (self._t[-1], self.delay_s)
        if self.blend_s > 0 and self._reading is not None and reading != self._reading:
            newest, delay = self._reading
            R_old, x_old, _ = self._read(t_s - delay, bisect.bisect_right(self._t, newest))
            if self._offset is not None:  # the served pose then: the old reading with the old offset at t_s
                start, rotation, shift = self._offset
                w = max(0.0, 1.0 - (t_s - start) / self.blend_s)
                R_old, x_old = exp_so3(w * rotation) @ R_old, x_old + w * shift
            R_new, x_new, _ = self._read(t_s - self.delay_s, len(self._t))
            self._offset = (t_s, log_so3(R_old @ R_new.T), x_old - x_new)
        self._reading = reading

    def frame_target(self, t_s: float, h_s: float, count: bool = True) -> FrameTarget:
        """Frame target of the step ``[t_s, t_s + h_s]``: the stream at ``t_s`` and its velocity over the step.

        Served blended (module doc). Counts the step's case (that of ``t_s``) unless ``count`` is False.
        """
        if not self._t:
            raise TaskError('target stream: no sample yet')
        self._blend_change(t_s)
        (R0, x0, event), (R1, x1, _) = self._served(t_s), self._served(t_s + h_s)
        self.counts[event] += count
        self.last_event = event
        return frame_target_between(R0, x0 - R0 @ self.point_m, R1, x1 - R1 @ self.point_m, h_s)

    def forget_before(self, t_s: float) -> None:
        """Drop samples no longer needed to read the stream at ``t_s`` or later (keeps two)."""
        k = bisect.bisect_right(self._t, t_s - self.delay_s - self.blend_s) - 2  # a blend reads the old samples
        if k > 0:
            del self._t[:k], self._R[:k], self._x[:k], self._log[:k]


class StreamTargeting:
    """Per-step targets from a stream whose samples arrive as messages (the controller node's logic).

    Parameters
    ----------
    stream : TargetStream
        Holds the samples.
    h_s : float
        Step, s.
    lock_step : bool
        Lock-step: the target of the state at ``t_i`` is ready once a sample at or after
        ``t_i + h + delay`` has arrived (the step is then interpolated, never extrapolated); real
        time: at once, with whatever has arrived.
    frame_point_m : (3,), optional
        Body point where the translation is measured (also :attr:`TargetStream.point_m`).
    rotation_weight_m : float, optional
        Rotation against translation, m/rad (:class:`jaw_inverse.targets.StepTarget`).
    """

    def __init__(self, stream: TargetStream, h_s: float, lock_step: bool, frame_point_m: Array | None = None,
                 rotation_weight_m: float | None = None, guard: TargetGuard | None = None) -> None:
        self.stream, self.h_s, self.lock_step = stream, h_s, lock_step
        self.frame_point_m, self.rotation_weight_m = frame_point_m, rotation_weight_m
        #: The plausibility monitor's guard of each step's target (None: unchecked).
        self.guard = guard
        self._violation: Violation | None = None
        #: Per answered step: sim time of the step minus the stamp of the newest sample then held, s.
        self.sample_age_s: list[float] = []

    def target(self, t_s: float) -> StepTarget | None:
        """The step target for the state at ``t_s``, or None while it cannot be built yet."""
        newest = self.stream.newest_s
        if newest is None or (self.lock_step and newest < t_s + self.h_s - self.stream.delay_s - 1e-12):
            return None
        self.sample_age_s.append(t_s - newest)
        frame = self.stream.frame_target(t_s, self.h_s)
        self.stream.forget_before(t_s)
        return StepTarget(frame=frame, frame_point_m=self.frame_point_m, rotation_weight_m=self.rotation_weight_m)

    def guarded(self, state: JawState, target: StepTarget) -> StepTarget:
        """``target`` checked by the guard: passed, or the last plausible one held.

        Raises
        ------
        PlausibilityError
            The monitor's action is ``'stop'`` and a limit is exceeded (the message names it).
        """
        if self.guard is None:
            return target
        checked, self._violation, stop = self.guard.check(state, target)
        if stop and self._violation is not None:  # the guard stops only on a violation
            raise PlausibilityError(self._violation.message())
        return checked

    def diagnostics(self) -> tuple[bool, dict[str, str]]:
        """Whether the latest step's target was not interpolated (a WARN), and the values to report.

        The values are ``stream_event``, ``sample_age_s`` (step time minus newest stamp),
        ``stream_delay_s`` (the delay read with, s) and the counts ``stream.<case>``.
        """
        values = {'stream_event': self.stream.last_event,
                  'sample_age_s': repr(self.sample_age_s[-1]) if self.sample_age_s else 'nan',
                  'stream_delay_s': repr(self.stream.delay_s)}
        values.update({f'stream.{k}': str(v) for k, v in sorted(self.stream.counts.items())})
        if self.guard is not None:
            values.update({f'monitor.{k}': str(v) for k, v in sorted(self.guard.monitor.counts.items())})
            values['monitor.held_steps'] = str(self.guard.held_steps)
            if self._violation is not None:
                values['monitor'] = self._violation.message()
        return self.stream.last_event not in ('interpolated', '') or self._violation is not None, values
