"""jaw_tasks.core.target_stream.StreamTargeting: when a step's target is ready, its ages, diagnostics, guard."""
from __future__ import annotations

import numpy as np
import pytest

from jaw_sim.model import build_model
from jaw_sim.rotations import exp_so3
from jaw_sim.state import JawState
from jaw_tasks.core.plausibility import PlausibilityError, PlausibilityLimits, PlausibilityMonitor, TargetGuard
from jaw_tasks.core.target_stream import StreamTargeting, TargetStream

H = 0.001  # s
DOWN = np.array([0.0, 0.0, -0.01])  # m/s: the body sinking 10 mm/s


def _targeting(lock_step: bool, guard: TargetGuard | None = None) -> StreamTargeting:
    return StreamTargeting(TargetStream(horizon_s=0.02), H, lock_step, guard=guard)


def test_lock_step_waits_for_the_sample_after_the_step_and_real_time_does_not() -> None:
    lock, real = _targeting(True), _targeting(False)
    for targeting in (lock, real):
        assert targeting.target(0.0) is None  # no sample yet
        targeting.stream.add(0.0, np.eye(3), np.zeros(3))
        targeting.stream.add(0.01, np.eye(3), DOWN * 0.01)
    assert lock.target(0.0095) is None  # needs a sample at or after 0.0105 s: the step would be extrapolated
    step = real.target(0.0095)
    assert step is not None and real.stream.last_event == 'interpolated'
    np.testing.assert_allclose(step.frame.v_m_s, DOWN, atol=1e-12)
    lock.stream.add(0.02, np.eye(3), DOWN * 0.02)
    step = lock.target(0.0095)
    assert step is not None and lock.stream.last_event == 'interpolated'
    np.testing.assert_allclose(step.frame.p_m, DOWN * 0.0095, atol=1e-15)
    assert lock.sample_age_s == [pytest.approx(0.0095 - 0.02)]  # the newest sample lies ahead of the step
    lock.stream.add(0.03, np.eye(3), DOWN * 0.03)
    lock.target(0.015)
    assert len(lock.stream) == 4  # two samples at or before the step kept
    lock.target(0.021)
    assert len(lock.stream) == 3  # the sample at 0 s forgotten


def test_diagnostics_warn_on_extrapolation_and_count_each_case() -> None:
    targeting = _targeting(False)
    targeting.stream.add(0.0, np.eye(3), np.zeros(3))
    targeting.stream.add(0.01, np.eye(3), DOWN * 0.01)
    targeting.target(0.005)
    warn, values = targeting.diagnostics()
    assert not warn and values['stream_event'] == 'interpolated'
    targeting.target(0.015)
    targeting.target(0.05)  # 40 ms past the newest sample, beyond the 20 ms horizon
    warn, values = targeting.diagnostics()
    assert warn and values['stream_event'] == 'held'
    assert (values['stream.interpolated'], values['stream.extrapolated'], values['stream.held']) == ('1', '1', '1')
    assert float(values['sample_age_s']) == pytest.approx(0.04)


@pytest.mark.parametrize('action', ['stop', 'hold'])
def test_the_guard_stops_or_holds_a_half_turn_target(action: str) -> None:
    model = build_model()
    guard = TargetGuard(PlausibilityMonitor(model, np.eye(3), np.zeros(3), PlausibilityLimits(action=action)))
    targeting = _targeting(False, guard)
    state = JawState.from_pose(np.eye(3), np.zeros(3), model.com_body_m)
    targeting.stream.add(0.0, np.eye(3), np.zeros(3))
    targeting.stream.add(0.01, np.eye(3), DOWN * 0.01)
    plausible = targeting.target(0.005)
    assert targeting.guarded(state, plausible) is plausible
    targeting.stream.add(0.02, exp_so3(np.array([np.pi - 0.01, 0.0, 0.0])), DOWN * 0.02)  # near a half turn
    half_turn = targeting.target(0.019)
    if action == 'stop':
        with pytest.raises(PlausibilityError, match='max_rotation_rad'):
            targeting.guarded(state, half_turn)
        return
    assert targeting.guarded(state, half_turn) is plausible
    warn, values = targeting.diagnostics()
    assert warn and values['monitor.held_steps'] == '1' and 'max_rotation_rad' in values['monitor']
