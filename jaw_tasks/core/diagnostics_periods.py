"""The simulator's diagnostics counters: totals, and per period since the previous diagnostics message.

:class:`DiagnosticsPeriods` turns a :class:`~jaw_tasks.core.pacing.StepPacer`'s counts into the values
of ``/jaw/simulator/diagnostics``: steps and late steps so far, the achieved step rate over the whole
stepping time, and the late steps and step rate of the period since the previous message (the first
period starts at the first step). Every time is passed in (s, ``time.monotonic()``), so it is tested
with explicit times.
"""
from __future__ import annotations

from jaw_tasks.core.pacing import StepPacer


class DiagnosticsPeriods:
    """Where the current diagnostics period started; the values of a message (then a new period starts)."""

    def __init__(self, lock_step: bool) -> None:
        self.lock_step = lock_step
        self._start: tuple[int, int, float] | None = None

    def origin(self, pacer: StepPacer, now_s: float) -> tuple[int, int, float]:
        """Steps, late steps and wall time (s) at the start of the period (the first step, at first)."""
        if self._start is not None:
            return self._start
        first = pacer.first_step_s
        return (1, 0, first) if first is not None else (pacer.steps, 0, now_s)

    def late_in_period(self, pacer: StepPacer, now_s: float) -> int:
        """Late steps since the period started."""
        return pacer.late_steps - self.origin(pacer, now_s)[1]

    def values(self, pacer: StepPacer, now_s: float) -> dict[str, object]:
        """The key-values of a diagnostics message at ``now_s``; the next period starts here.

        Rates are in Hz (``nan`` before a rate can be measured); ``stepping_wall_time_s`` in s.
        """
        stepping_s = pacer.stepping_s(now_s)
        steps0, late0, wall0 = self.origin(pacer, now_s)
        values: dict[str, object] = {
            'steps': pacer.steps, 'late_steps': pacer.late_steps, 'lock_step': self.lock_step,
            'stepping_wall_time_s': repr(stepping_s),
            'step_rate_hz': repr((pacer.steps - 1) / stepping_s if stepping_s > 0 else float('nan')),
            'late_steps_in_period': pacer.late_steps - late0,
            'period_step_rate_hz': repr((pacer.steps - steps0) / (now_s - wall0) if now_s > wall0 else float('nan'))}
        self._start = (pacer.steps, pacer.late_steps, now_s)
        return values
