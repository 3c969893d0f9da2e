"""ROS 2 node ``mocap_source``: replays a tracking file on ``/jaw/target_pose`` as the tracker streamed it.

Reads a C3D, TRC or CSV file (:class:`jaw_tasks.io.source.RecordedSource`: units, frame, point and
the tracker-to-skull registration are parameters) and publishes each sample's body-frame pose in
the skull frame, stamped with the sample's time (the first sample at 0), at the file's own rate:

* ``pace: clock`` (lock-step): on each ``/clock`` tick, every sample stamped up to the tick plus
  ``lookahead_s`` (at least the clock period plus one sample interval, so the controller holds the
  sample after each step);
* ``pace: wall`` (real time): each sample when its time has passed on the wall clock, from the
  moment ``min_subscribers`` readers matched.

Dropouts (frames without a pose) are not sent; they are counted. At the end it publishes
``/jaw/mocap/diagnostics`` (samples, sent, dropouts, rate, mean fit residual) and is done.
"""
from __future__ import annotations

import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from jaw_sim.model import ModelConfig, build_model
from jaw_tasks.io.recording import TrackingFileError
from jaw_tasks.io.source import RecordedSource, transform_from_pose7
from jaw_tasks.ros.env import run_node, wait_for_acks
from jaw_tasks.ros.parameters import declare_config, descriptor
from jaw_tasks.ros.qos import PUBLISHER_QOS, subscriber_qos
from jaw_tasks.wire import messages as m
from jaw_tasks.wire.diagnostics import OK, WARN, diagnostics_cdr

MOCAP_DIAGNOSTICS = '/jaw/mocap/diagnostics'
#: Wall-clock period of the source's timer (matching, wall pacing), s.
TICK_S = 0.001
_IDENTITY7 = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]


class MocapSourceNode(Node):
    """Streams a tracking file (see the module doc)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('mocap_source', **kwargs)
        d = self.declare_parameter
        path = d('file', '', descriptor('tracking file (.c3d, .trc, .csv)')).value
        fmt = d('format', 'auto', descriptor("'auto' (by suffix), 'c3d', 'trc' or 'csv'",
                                             choices=('auto', 'c3d', 'trc', 'csv'))).value
        text = {name: d(name, '', descriptor(doc)).value for name, doc in (
            ('length_unit', "length unit of a file that does not declare it: 'm', 'cm', 'mm' ('' = from the file)"),
            ('angle_unit', "angle unit of rotation-vector columns: 'rad', 'deg' ('' = from the file)"),
            ('frame', "frame of the positions if the file does not say ('' = skull)"),
            ('point', "body point the pose positions refer to if the file does not say ('' = from the file)"))}
        to_skull = d('tracker_to_skull', _IDENTITY7, descriptor(
            'registration: tracker frame in the skull frame, [x_m, y_m, z_m, qx, qy, qz, qw]')).value
        self.pace = d('pace', 'clock', descriptor("'clock' (lock-step) or 'wall' (real time)",
                                                  choices=('clock', 'wall'))).value
        self.lookahead_ns = round(1e9 * d('lookahead_s', 0.05, descriptor(
            "pace 'clock': publish samples up to this far ahead of /clock, s", float_range=(0.0, 10.0))).value)
        self.min_subscribers = d('min_subscribers', 1, descriptor(
            f'matched {m.TARGET_POSE} subscribers before the first sample goes out', int_range=(0, 100))).value
        model = build_model(declare_config(self, 'model', ModelConfig))
        if not path:
            raise TrackingFileError('file: required (a .c3d, .trc or .csv tracking file)')
        registration = transform_from_pose7(list(to_skull)) if list(to_skull) != _IDENTITY7 else None
        self.source = RecordedSource(path, model, fmt, tracker_to_skull=registration,
                                     **{k: v or None for k, v in text.items()})
        self.error: str | None = None
        self.published: dict[str, int] = {m.TARGET_POSE: 0, MOCAP_DIAGNOSTICS: 0}
        self._pub = self.create_publisher(PoseStamped, m.TARGET_POSE, PUBLISHER_QOS)
        self._diag = self.create_publisher(DiagnosticArray, MOCAP_DIAGNOSTICS, PUBLISHER_QOS)
        self._matched_at: float | None = None
        self._clock_ns = 0
        self.create_subscription(Clock, m.CLOCK, self.on_clock, subscriber_qos(True), raw=True)
        self.create_timer(TICK_S, self.on_tick, clock=RosClock(clock_type=ClockType.STEADY_TIME))

    @property
    def done(self) -> bool:
        """True once every sample is out and the summary is published."""
        return self.published[MOCAP_DIAGNOSTICS] > 0

    def on_clock(self, data: bytes) -> None:
        """Pace ``clock``: release the samples up to the tick plus the lookahead."""
        self._clock_ns = m.cdr_stamp_ns('rosgraph_msgs/msg/Clock', data) or 0
        self._release()

    def on_tick(self) -> None:
        """Wait for the subscribers; pace ``wall``: release the samples whose time has come."""
        if self._matched_at is None:
            if self._pub.get_subscription_count() < self.min_subscribers:
                return
            self._matched_at = time.monotonic()
        self._release()

    def _release(self) -> None:
        if self._matched_at is None or self.done:
            return
        if self.pace == 'wall':
            until = round((time.monotonic() - self._matched_at) * 1e9)
        else:
            until = self._clock_ns + self.lookahead_ns
        for t_ns, R, p in self.source.due(until):
            self._pub.publish(m.pose_cdr(R, p, t_ns))
            self.published[m.TARGET_POSE] += 1
        if self.source.done:
            self._publish_summary()

    def _publish_summary(self) -> None:
        s = self.source
        values = {'samples': len(s.stamps_ns), 'sent': s.sent, 'dropouts': s.dropouts,
                  'rate_hz': repr(s.recording.rate_hz), 'mean_fit_residual_m': repr(s.mean_residual_m)}
        level = WARN if s.dropouts else OK
        message = f'{s.dropouts} dropout(s) of {len(s.stamps_ns)} samples' if s.dropouts else 'all samples sent'
        self._diag.publish(diagnostics_cdr('mocap_source', level, message, s.last_stamp_ns, values))
        self.published[MOCAP_DIAGNOSTICS] += 1

    def finish(self) -> None:
        """Wait until subscribers have acknowledged every published sample."""
        wait_for_acks((self._pub, self._diag))


def main(args: list[str] | None = None) -> int:
    """``ros2 run jaw_lab mocap_source --ros-args -p file:=recording.c3d [-p pace:=wall]``."""
    return run_node(MocapSourceNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
