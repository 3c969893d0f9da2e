"""jaw_tasks.core.stream_run with a live feed: a 67 Hz stream arriving as in real time, late-answer bursts.

Each sample reaches the controller 2 ms after its stamp (the first at the start), as a tracker
sends it; 20 % of the answers are late in bursts of up to 32 steps (applied one step late, the
previous answer held), h = 1 ms. The real-time defaults of the controller node (the stream read
one measured sample interval in the past, a late sample's correction blended over 20 ms, the
chase time the stream's interval) stay bounded and never stop; the old ones (no delay, no blend,
chase time h) are stopped by the plausibility monitor within 0.1 s, late answers or not.
"""
from __future__ import annotations

import numpy as np

from jaw_inverse.settings import ControllerConfig
from jaw_tasks.core.loop import RunConfig
from jaw_tasks.core.postures import posture
from jaw_tasks.core.stream_run import StreamTask, burst_pattern, run_stream
from jaw_tasks.core.target_stream import TargetStream
from tests.support.mocap_streams import incisor_b, tracker_samples
from tests.support.stream_cases import H, _stream

SAMPLES = tracker_samples(1.0, True)
LATE = burst_pattern(1000, 0.2, 32, seed=0)
#: The node's default blend, s (``stream.blend_s``).
BLEND_S = 0.02


def _live(delay_s: float | None, blend_s: float, chase_time_s: float, late: np.ndarray | None):
    task = StreamTask('live67', posture('REST'), TargetStream(delay_s=delay_s, point_m=incisor_b(), blend_s=blend_s),
                      1.0, frame_point_m=incisor_b())
    config = RunConfig(h_s=H, controller=ControllerConfig(chase_time_s=chase_time_s))
    return run_stream(task, config, late=late, feed=SAMPLES, arrival_latency_s=0.002)


def test_the_real_time_defaults_stay_bounded_under_late_bursts_and_never_stop() -> None:
    interval = _stream(SAMPLES).interval_s  # the chase time the node takes: the stream's measured interval
    assert interval is not None and 0.014 < interval < 0.015
    series, report = _live(None, BLEND_S, interval, LATE)
    assert report.error is None and series.n == 1000 and report.late_steps == LATE.sum() == 210
    assert not report.monitor_counts
    to_target = np.linalg.norm(series['incisor_m'] - series['target_incisor_m'], axis=1)
    assert to_target.mean() < 0.05e-3 and to_target.max() < 0.5e-3  # the first steps: REST to the first sample
    assert np.abs(series['twist'][:, 3:]).max() < 3.0  # rad/s (the limit: 15)
    assert report.stream_events['interpolated'] > 800


def test_the_old_real_time_defaults_are_stopped_by_the_monitor() -> None:
    for late in (None, LATE):
        series, report = _live(0.0, 0.0, 0.0, late)
        assert report.error is not None and 'max_angular_speed_rad_s' in report.error
        assert series.n < 100 and report.stream_events['interpolated'] == 0
