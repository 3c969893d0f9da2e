"""jaw_tasks.core.diagnostics_periods: the simulator's totals and per-period counts, with explicit times."""
from __future__ import annotations

import math

import pytest

from jaw_tasks.core.diagnostics_periods import DiagnosticsPeriods
from jaw_tasks.core.pacing import StepPacer


def _step(pacer: StepPacer, times_s: list[float]) -> None:
    for t in times_s:
        pacer.on_answer(t, current=True)
        pacer.stepped(t)


def test_totals_and_periods_count_from_the_first_step_then_from_each_message() -> None:
    pacer = StepPacer(1e-3, lock_step=True, realtime_wait_s=0.0, timeout_s=1.0, now_s=0.0)
    periods = DiagnosticsPeriods(lock_step=True)
    _step(pacer, [10.0 + 1e-3 * k for k in range(11)])  # 11 steps, 1 ms apart
    pacer.late_steps = 3
    first = periods.values(pacer, 10.010)
    assert (first['steps'], first['late_steps'], first['late_steps_in_period'], first['lock_step']) == (11, 3, 3, True)
    assert float(first['step_rate_hz']) == pytest.approx(1000.0)
    assert float(first['period_step_rate_hz']) == pytest.approx(1000.0)  # 10 intervals since the first step
    assert float(first['stepping_wall_time_s']) == pytest.approx(0.010)
    _step(pacer, [10.011 + 1e-3 * k for k in range(5)])
    pacer.late_steps = 4
    assert periods.late_in_period(pacer, 10.020) == 1
    second = periods.values(pacer, 10.020)
    assert (second['steps'], second['late_steps_in_period']) == (16, 1)
    assert float(second['period_step_rate_hz']) == pytest.approx(500.0)  # 5 steps in the 10 ms since the first message
    assert float(second['step_rate_hz']) == pytest.approx(750.0)  # 15 intervals in 20 ms
    assert periods.late_in_period(pacer, 10.021) == 0


def test_before_the_first_step_rates_are_not_a_number() -> None:
    pacer = StepPacer(1e-3, lock_step=False, realtime_wait_s=2e-4, timeout_s=1.0, now_s=0.0)
    values = DiagnosticsPeriods(lock_step=False).values(pacer, 5.0)
    assert (values['steps'], values['late_steps'], values['late_steps_in_period']) == (0, 0, 0)
    assert math.isnan(float(values['step_rate_hz'])) and math.isnan(float(values['period_step_rate_hz']))
