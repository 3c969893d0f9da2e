"""jaw_tasks.core.target_stream in real time: the measured delay and the blend make a live stream's target continuous.

A live stream is fed as a tracker sends it: each sample arrives some milliseconds after its stamp
(seeded jitter, one sample in ten 30 ms late), read every 1 ms step. Without a delay the target is
extrapolated past the newest sample and jumps when the next one arrives; read one measured sample
interval in the past and with the blend, its step-to-step change stays within twice the fastest
speed of the recorded motion times h.
"""
from __future__ import annotations

import numpy as np

from jaw_tasks.core.target_stream import MEASURED_INTERVALS, TargetStream
from tests.support.mocap_streams import incisor_b, tracker_samples
from tests.support.stream_cases import H, _stream

SAMPLES = tracker_samples(1.0, True)  # 67 Hz, 14-15 ms apart, quantised to 0.01 mm / 0.01 rad


def _arrivals(seed: int = 3) -> np.ndarray:
    rng = np.random.default_rng(seed)
    latency = rng.uniform(0.0, 0.005, len(SAMPLES))
    latency[rng.random(len(SAMPLES)) < 0.1] = 0.03
    latency[0] = 0.0
    return np.array([t for t, _, _ in SAMPLES]) + latency


def _live_targets(stream: TargetStream) -> np.ndarray:
    """The incisor target of each 1 ms step of 1 s, the samples added as they arrive."""
    b, arrivals, k, targets = incisor_b(), _arrivals(), 0, []
    for i in range(1000):
        while k < len(SAMPLES) and arrivals[k] <= i * H + 1e-12:
            stream.add(*SAMPLES[k])
            k += 1
        frame = stream.frame_target(i * H, H)
        targets.append(frame.R @ b + frame.p_m)
    return np.array(targets)


def _fastest_m_s() -> float:
    b = incisor_b()
    x = np.array([R @ b + p for _, R, p in SAMPLES])
    return float((np.linalg.norm(np.diff(x, axis=0), axis=1) / np.diff([t for t, _, _ in SAMPLES])).max())


def test_measured_delay_and_blend_keep_the_live_target_continuous_where_the_old_one_jumped() -> None:
    bound = 2 * _fastest_m_s() * H  # the recorded motion's fastest step, twice
    old = np.linalg.norm(np.diff(_live_targets(TargetStream(point_m=incisor_b())), axis=0), axis=1)
    new_stream = TargetStream(delay_s=None, point_m=incisor_b(), blend_s=0.02)
    new = np.linalg.norm(np.diff(_live_targets(new_stream), axis=0), axis=1)
    assert old.max() > 10 * bound  # a late sample moved the old target by millimetres within one step
    assert new.max() < bound
    intervals = np.diff([t for t, _, _ in SAMPLES[:MEASURED_INTERVALS + 1]])
    assert new_stream.delay_s == new_stream.interval_s == np.median(intervals)
    assert new_stream.counts['interpolated'] > 500  # extrapolated only while a 30 ms late sample is awaited


def test_a_stream_whose_samples_are_all_there_is_served_exactly_as_read() -> None:
    """Lock-step and the library loop: no reading ever changes, so the blend changes no bit."""
    plain, blended = _stream(SAMPLES, point_m=incisor_b()), _stream(SAMPLES, point_m=incisor_b(), blend_s=0.02)
    for i in range(0, 1000, 7):
        a, b = plain.frame_target(i * H, H), blended.frame_target(i * H, H)
        assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))


def test_the_measured_interval_is_the_median_of_the_first_intervals_and_then_fixed() -> None:
    stream = TargetStream(delay_s=None)
    R, p = np.eye(3), np.zeros(3)
    for k, t in enumerate((0.0, 0.015, 0.029, 0.059, 0.074, 0.089, 0.2)):  # one dropout (30 ms) among them
        stream.add(t, R, p + k * 1e-4)
        if k == 2:
            assert stream.interval_s is None and np.isclose(stream.delay_s, 0.0145)  # the median so far
    assert np.isclose(stream.interval_s, 0.015) and stream.delay_s == stream.interval_s  # 0.111 s later: fixed
