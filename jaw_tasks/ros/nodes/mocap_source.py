"""ROS 2 node ``mocap_source``: replays a tracking file on ``/jaw/target_pose`` as the tracker streamed it.

Reads a C3D, TRC or CSV file or ArtiSynth probes (:class:`jaw_tasks.io.source.RecordedSource`: units, frame, point and
the tracker-to-skull registration are parameters) and publishes each sample's body-frame pose in
the skull frame, stamped with the sample's time (the first sample at 0), at the file's own rate:

* ``pace: clock`` (lock-step): on each ``/clock`` tick, every sample stamped up to the tick plus
  ``lookahead_s`` (at least the clock period plus one sample interval, so the controller holds the
  sample after each step);
* ``pace: wall`` (real time): each sample when its time has passed on the simulation's clock as
  the wall clock runs it (system time minus the system-to-sim offset of the ``/clock`` ticks, see
  below); before the simulation starts (clock at 0, waiting for its first answer), the samples
  up to ``max_clock_extrapolation_s``.

Dropouts (frames without a pose) are not sent; each is a WARN on ``/jaw/mocap/diagnostics``, and
each pose fitted to markers an OK there with its ``fit_residual_m``. In lock-step the sample after
a gap goes out with the gap's first dropout (the controller interpolates across it); a gap longer
than ``max_gap_s`` is refused at start. At the end it publishes the summary (samples, sent,
dropouts, gaps, the longest gap, rate, mean fit residual and the registration: its method, the
``tracker_to_skull`` used, the jaw markers and their RMS residual) and is done.

Live (``input_topic`` set, no ``file``): relays a tracker driver's ``geometry_msgs/PoseStamped`` (its
rigid body in the tracker frame, stamped with the capture time on the system clock) to
``/jaw/target_pose`` as the jaw body pose in the skull frame, ``T_ts T body_in_rigid_body``
(:func:`jaw_tasks.core.tracking.jaw_pose_from_driver`; both transforms are parameters, from a
static trial at IP, :func:`jaw_tasks.core.tracking.body_in_rigid_body`). The stamp is moved to
the simulation's clock by the offset between the system clock and the sim time,
``t_sim = stamp - min(system_at_tick - sim_at_tick)`` over the ``/clock`` ticks since the
simulation started (a tick arrives late, never early): the driver's spacing of samples is kept
exactly (a stamp moved by each arrival's or each tick's delay turns jitter into velocity and
reorders samples) and its latency reaches the controller as the age of the newest sample. Until
the simulation has started (its clock at 0, waiting for its first answer) stamps are held at
``max_clock_extrapolation_s`` at most, and a sample whose stamp would not be later than the last
one relayed is dropped (the controller refuses stamps that do not increase). Nothing is relayed
before ``min_subscribers`` have matched (in the graph the controller and the recorder: a pose the
controller used and the bag lacks would make the bag's tracking errors wrong). It relays until
stopped.
"""
from __future__ import annotations

import time
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from rosgraph_msgs.msg import Clock

from jaw_sim.model import ModelConfig, build_model
from jaw_tasks.core.tracking import RigidTransform, jaw_pose_from_driver
from jaw_tasks.io.recording import DEFAULT_MAX_GAP_S, DEFAULT_REFERENCE_POSTURE, TrackingFileError
from jaw_tasks.io.registration import transform_from_values
from jaw_tasks.io.source import RecordedSource
from jaw_tasks.ros.env import run_node, wait_for_acks
from jaw_tasks.ros.parameters import declare_config, descriptor
from jaw_tasks.ros.qos import PUBLISHER_QOS, subscriber_qos
from jaw_tasks.wire import messages as m
from jaw_tasks.wire.diagnostics import OK, WARN, diagnostics_cdr

MOCAP_DIAGNOSTICS = m.MOCAP_DIAGNOSTICS  # a graph topic: the recorder subscribes to it from the start
#: Wall-clock period of the source's timer (matching, wall pacing), s.
TICK_S = 0.001
_IDENTITY7 = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]


class MocapSourceNode(Node):
    """Streams a tracking file (see the module doc)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('mocap_source', **kwargs)
        d = self.declare_parameter
        path = d('file', '', descriptor('tracking file (.c3d, .trc, .csv; ArtiSynth probes .art, .txt)')).value
        fmt = d('format', 'auto', descriptor("'auto' (by suffix), 'c3d', 'trc', 'csv' or 'probe' (ArtiSynth)",
                                             choices=('auto', 'c3d', 'trc', 'csv', 'probe'))).value
        text = {name: d(name, '', descriptor(doc)).value for name, doc in (
            ('length_unit', "length unit of a file that does not declare it: 'm', 'cm', 'mm' ('' = from the file)"),
            ('angle_unit', "angle unit of rotation-vector columns: 'rad', 'deg' ('' = from the file)"),
            ('frame', "frame of the positions if the file does not say ('' = skull)"),
            ('point', "body point the pose positions refer to if the file does not say ('' = from the file)"),
            ('orientation_probe', 'ArtiSynth position probe data file: its axis-angle orientation probe file'),
            ('marker_body_coordinates', "markers' jaw body-frame coordinates, a CSV marker,x_mm,y_mm,z_mm "
                                        "('' = a static trial or the file's own)"),
            ('skull_marker_coordinates', "head markers' skull-frame coordinates, a CSV marker,x_mm,y_mm,z_mm: the "
                                         "static trial fits tracker_to_skull to them ('' = none)"),
            ('displacement_of', "pose files: read the values as displacements of this body point (with the "
                                "rotation about it) from reference_posture ('' = positions)"))}
        static_trial_s = d('static_trial_s', 0.0, descriptor(
            'markers: register from a static trial, the first static_trial_s of the file held in reference_posture, '
            's (0 = none)', float_range=(0.0, 3600.0))).value
        reference_posture = d('reference_posture', DEFAULT_REFERENCE_POSTURE, descriptor(
            'posture of the static trial and of zero displacement (IP, OPEN, CLOSE, DEV15, DEV10, REST)')).value
        max_gap_s = d('max_gap_s', DEFAULT_MAX_GAP_S, descriptor(
            'longest gap between two samples with a pose that is bridged (interpolated), s; a longer one is refused',
            float_range=(1e-6, 3600.0))).value
        probe_rate_hz = d('probe_rate_hz', 0.0, descriptor(
            'ArtiSynth probes: sample rate, Hz (0 = the knots of linear probes sharing them, else 100 Hz)',
            float_range=(0.0, 10000.0))).value
        to_skull = d('tracker_to_skull', _IDENTITY7, descriptor(
            'registration: the tracker frame in the skull frame (x_skull = R x_tracker + p): [x_m, y_m, z_m, qx, qy, '
            'qz, qw], or 12 (3x4 [R | p_m]) or 16 (4x4) values row by row')).value
        body_in_rigid = d('body_in_rigid_body', _IDENTITY7, descriptor(
            "live: the jaw body frame in the driver's rigid-body frame, [x_m, y_m, z_m, qx, qy, qz, qw]")).value
        input_topic = d('input_topic', '', descriptor(
            "live: a tracker driver's geometry_msgs/PoseStamped topic to relay ('' = replay file)")).value
        self.max_ahead_ns = round(1e9 * d('max_clock_extrapolation_s', 0.05, descriptor(
            "live and pace 'wall': before the simulation starts (clock at 0), samples are stamped / released up "
            'to this sim time, s', float_range=(0.0, 10.0))).value)
        self.pace = d('pace', 'clock', descriptor("'clock' (lock-step) or 'wall' (real time)",
                                                  choices=('clock', 'wall'))).value
        self.lookahead_ns = round(1e9 * d('lookahead_s', 0.05, descriptor(
            "pace 'clock': publish samples up to this far ahead of /clock, s", float_range=(0.0, 10.0))).value)
        self.min_subscribers = d('min_subscribers', 1, descriptor(
            f'matched {m.TARGET_POSE} subscribers before the first sample goes out', int_range=(0, 100))).value
        model = build_model(declare_config(self, 'model', ModelConfig))
        if bool(path) == bool(input_topic):
            raise TrackingFileError('file or input_topic: give exactly one (a tracking file to replay, or a '
                                    'driver topic to relay)')
        registration = list(to_skull) if list(to_skull) != _IDENTITY7 else None
        self.error: str | None = None
        self.published: dict[str, int] = {m.TARGET_POSE: 0, MOCAP_DIAGNOSTICS: 0}
        self._pub = self.create_publisher(PoseStamped, m.TARGET_POSE, PUBLISHER_QOS)
        self._diag = self.create_publisher(DiagnosticArray, MOCAP_DIAGNOSTICS, PUBLISHER_QOS)
        self._matched_at: float | None = None
        self._summarised = False
        self._clock_ns = 0
        self._anchor: tuple[int, int] | None = None  # latest /clock tick: (sim ns, system ns - sim ns)
        self.source: RecordedSource | None = None
        if input_topic:
            self._to_skull = transform_from_values(registration) if registration else RigidTransform.identity()
            self._body_in_rigid = transform_from_values(list(body_in_rigid), 'body_in_rigid_body')
            self._last_relayed_ns = -1  # stamps go out increasing (the controller rejects others)
            #: Live: samples relayed and their ages on arrival (system clock minus stamp), s.
            self.relayed_ages_s: list[float] = []
            self.create_subscription(PoseStamped, input_topic, self.on_driver_pose, qos_profile_sensor_data, raw=True)
        else:
            self.source = RecordedSource(path, model, fmt, tracker_to_skull=registration,
                                         probe_rate_hz=probe_rate_hz or None, static_trial_s=static_trial_s or None,
                                         reference_posture=reference_posture, max_gap_s=max_gap_s,
                                         **{k: v or None for k, v in text.items()})
        self.create_subscription(Clock, m.CLOCK, self.on_clock, subscriber_qos(True), raw=True)
        self.create_timer(TICK_S, self.on_tick, clock=RosClock(clock_type=ClockType.STEADY_TIME))

    @property
    def done(self) -> bool:
        """Replay: true once every sample is out and the summary is published (live: never)."""
        return self._summarised

    def on_clock(self, data: bytes) -> None:
        """Keep the sim time; pace ``clock``: release the samples up to the tick plus the lookahead."""
        self._clock_ns = m.cdr_stamp_ns('rosgraph_msgs/msg/Clock', data) or 0
        offset = time.time_ns() - self._clock_ns
        if self._clock_ns > 0 and self._anchor is not None and self._anchor[0] > 0:
            offset = min(offset, self._anchor[1])  # a tick is delivered late, never early: the least offset
        self._anchor = self._clock_ns, offset
        self._release()

    def on_driver_pose(self, data: bytes) -> None:
        """Live: relay a driver pose as the jaw pose in the skull frame, stamped in sim time with its age kept."""
        if self._anchor is None or self._matched_at is None:
            return  # no sim time yet, or a subscriber (the recorder) would miss it
        stamp_ns, R, p = m.pose_from_cdr(data)
        age_ns = time.time_ns() - stamp_ns
        tick_ns, offset_ns = self._anchor
        t_ns = stamp_ns - offset_ns if tick_ns > 0 else min(stamp_ns - offset_ns, self.max_ahead_ns)
        if t_ns < 0 or not np.isfinite(R).all() or t_ns <= self._last_relayed_ns:
            return  # before the start every stamp is clamped to the same time: only the first goes out
        self._last_relayed_ns = t_ns
        jaw = jaw_pose_from_driver(RigidTransform(R, p), self._to_skull, self._body_in_rigid)
        self._pub.publish(m.pose_cdr(jaw.R, jaw.p_m, t_ns))
        self.published[m.TARGET_POSE] += 1
        self.relayed_ages_s.append(age_ns * 1e-9)

    def on_tick(self) -> None:
        """Wait for the subscribers; pace ``wall``: release the samples whose time has come."""
        if self._matched_at is None:
            if self._pub.get_subscription_count() < self.min_subscribers:
                return
            self._matched_at = time.monotonic()
        self._release()

    def _release(self) -> None:
        if self._matched_at is None or self.done or self.source is None:
            return
        if self.pace == 'wall':
            if self._anchor is None:
                return
            tick_ns, offset_ns = self._anchor
            until = time.time_ns() - offset_ns if tick_ns > 0 else self.max_ahead_ns
        else:
            until = self._clock_ns + self.lookahead_ns
        for t_ns, R, p, residual in self.source.due(until, through_gaps=self.pace == 'clock'):
            if R is None or p is None:  # a dropout: reported, not sent
                self._publish_diagnostics(WARN, 'dropout', t_ns, {'dropouts': self.source.dropouts})
                continue
            self._pub.publish(m.pose_cdr(R, p, t_ns))
            self.published[m.TARGET_POSE] += 1
            if self.source.recording.marker_names and not self.source.recording.has_pose:
                self._publish_diagnostics(OK, 'fitted', t_ns, {'fit_residual_m': repr(residual)})
        if self.source.done:
            self._publish_summary(self.source)

    def _publish_summary(self, s: RecordedSource) -> None:
        level = WARN if s.dropouts else OK
        message = (f'{s.dropouts} dropout(s) of {len(s.stamps_ns)} samples in {s.gaps} gap(s), the longest '
                   f'{s.longest_gap_s:.3f} s' if s.dropouts else 'all samples sent')
        self._publish_diagnostics(level, message, s.last_stamp_ns, s.report())
        self._summarised = True

    def _publish_diagnostics(self, level: int, message: str, t_ns: int, values: dict[str, object]) -> None:
        self._diag.publish(diagnostics_cdr('mocap_source', level, message, t_ns, values))
        self.published[MOCAP_DIAGNOSTICS] += 1

    def summary(self) -> dict[str, object]:
        """What the source did (the exit report's ``summary``).

        ``samples`` (in the file; live: relayed), ``sent``, ``dropouts``, a replay's gaps and
        registration (:meth:`jaw_tasks.io.source.RecordedSource.report`) and, live, ``relayed_ages_s``
        (each relayed sample's age on arrival, s).
        """
        if self.source is None:
            relayed = self.published[m.TARGET_POSE]
            return {'samples': relayed, 'sent': relayed, 'dropouts': 0, 'relayed_ages_s': list(self.relayed_ages_s)}
        return {**self.source.report(), 'relayed_ages_s': []}

    def finish(self) -> None:
        """Wait until subscribers have acknowledged every published sample."""
        wait_for_acks((self._pub, self._diag))


def main(args: list[str] | None = None) -> int:
    """``ros2 run jaw_lab mocap_source --ros-args -p file:=recording.c3d [-p pace:=wall]``."""
    return run_node(MocapSourceNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
