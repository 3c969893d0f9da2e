"""Latency compensation (jaw_tasks.core.latency): fixed delays, the lag measured on the wall clock,
and the closed loop with a known delay between answer and application."""
from __future__ import annotations

import numpy as np
import pytest

from jaw_inverse.settings import ControllerConfig
from jaw_sim.fused import FusedSimulator
from jaw_sim.model import build_model
from jaw_tasks.core.latency import MAX_LAG_STEPS, ActuationDelay, AnswerAhead, MeasuredLag
from jaw_tasks.core.loop import RunConfig
from jaw_tasks.core.postures import posture
from jaw_tasks.core.stream_run import StreamTask, run_stream
from jaw_tasks.core.target_stream import TargetStream
from tests.support.mocap_streams import incisor_b, tracker_samples

H = 1e-3


def test_actuation_delay_applies_each_answer_d_steps_later() -> None:
    delay = ActuationDelay(2, np.zeros(1))
    applied = [delay.push(np.array([float(i)]))[0] for i in range(1, 6)]
    assert applied == [0.0, 0.0, 1.0, 2.0, 3.0]
    assert [a[0] for a in delay.pending] == [4.0, 5.0]
    assert ActuationDelay(0, np.zeros(1)).push(np.array([7.0]))[0] == 7.0
    with pytest.raises(Exception, match='actuation_delay_steps'):
        ActuationDelay(-1, np.zeros(1))


def test_measured_lag_reads_the_simulators_wall_clock_grid() -> None:
    """Grid start 10 s, states arrive 50-400 us after their step (the least sets the grid), h = wait = 1 ms."""
    lag = MeasuredLag(H, wait_s=1e-3)
    assert lag.answered(0.0, 3.0) == 0  # no state after 0 yet: nothing to measure against
    lag.state_received(0.0, 9.0)  # the state at 0 goes out before the grid starts: skipped
    for k, late_s in zip(range(1, 6), (4e-4, 5e-5, 2e-4, 1e-4, 3e-4), strict=True):
        lag.state_received(k * H, 10.0 + k * H + late_s)
    t = 5 * H  # arrived at 10 + t + 0.3 ms; the step from t is due at 10 + t + h (+ 50 us), waits 1 ms
    for sent_after_s, missed in ((0.5e-3, 0), (2.0e-3, 0), (2.1e-3, 1), (3.2e-3, 2), (50e-3, MAX_LAG_STEPS)):
        assert lag.answered(t, 10.0 + t + sent_after_s) == missed, sent_after_s
    assert lag.last_steps == MAX_LAG_STEPS
    # a state that went out 3 ms behind the grid (a simulator running late) waits from its arrival
    lag.state_received(6 * H, 10.0 + 9e-3 + 5e-5)
    assert lag.answered(6 * H, 10.0 + 9e-3 + 0.9e-3) == 0 and lag.answered(6 * H, 10.0 + 9e-3 + 1.2e-3) == 1


def test_answer_ahead_predicts_with_the_answers_still_in_the_pipe() -> None:
    """Delay 2 plus one measured step: the state 3 steps on, stepped with the two pending answers, then the latest."""
    model = build_model()
    ahead = AnswerAhead(model, H, delay_steps=2)
    answers = [np.full(model.n_activations, a) for a in (0.1, 0.3, 0.2)]
    for i, a in enumerate(answers):
        ahead.answered(i * H, a, 0.0)
    assert ahead.steps_ahead() == 2
    start = posture('REST').state(model)
    reference = FusedSimulator(model, H, start)
    for a in (answers[1], answers[2], answers[2]):
        reference.step(a)
    predicted = ahead.predict(start, 3)
    np.testing.assert_allclose(predicted.com_m, reference.state.as_received(model.com_body_m).com_m, atol=1e-15)
    np.testing.assert_allclose(predicted.omega_rad_s, reference.state.omega_rad_s, atol=1e-12)
    assert ahead.compensator.compensated_steps == 1 and ahead.predict(start, 0) is start


def _task(duration_s: float = 0.5) -> StreamTask:
    stream = TargetStream()
    for t, R, p in tracker_samples(duration_s):
        stream.add(t, R, p)
    return StreamTask('mocap67', posture('REST'), stream, duration_s, frame_point_m=incisor_b())


def _error_to_stream(series) -> np.ndarray:
    return np.linalg.norm(series['incisor_m'] - series['target_incisor_m'], axis=1)


@pytest.mark.parametrize('delay_steps', [1, 2])
def test_a_known_delay_is_compensated_and_without_compensation_the_deadbeat_loop_spins_out(delay_steps: int) -> None:
    """67 Hz stream quantised to 0.01 mm / 0.01 rad, h = 1 ms, chase time h (the paper's), every answer
    applied ``delay_steps`` later. Measured: compensated mean 0.001-0.002 mm, max 0.24 mm (the first
    steps, from REST); uncompensated the monitor stops the run within 10 steps (angular or incisor speed)."""
    config = RunConfig(h_s=H)
    series, report = run_stream(_task(), config, delay_steps=delay_steps, compensate_latency=True)
    assert report.error is None and series.n == 500 and report.compensated_steps == 500
    error = _error_to_stream(series)
    assert error.mean() < 0.01e-3 and error[50:].max() < 0.05e-3
    _, plain = run_stream(_task(), config, delay_steps=delay_steps)
    assert plain.error is not None and 'implausible for a jaw' in plain.error and plain.compensated_steps == 0


def test_a_known_delay_with_a_chase_time_tracks_ten_times_better_compensated() -> None:
    """Chase time 15 ms, delay 1: both bounded; measured mean 0.008 mm compensated, 0.092 mm not."""
    config = RunConfig(h_s=H, controller=ControllerConfig(chase_time_s=0.015))
    compensated = _error_to_stream(run_stream(_task(), config, delay_steps=1, compensate_latency=True)[0])
    series, report = run_stream(_task(), config, delay_steps=1)
    assert report.error is None and series.n == 500
    assert compensated.mean() < 0.02e-3 and _error_to_stream(series).mean() > 0.05e-3


def test_late_pattern_and_fixed_delay_are_exclusive() -> None:
    late = np.zeros(500, dtype=bool)
    late[3] = True
    with pytest.raises(ValueError, match='late and delay_steps'):
        run_stream(_task(), RunConfig(h_s=H), late=late, delay_steps=1)
