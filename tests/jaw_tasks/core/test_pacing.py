"""jaw_tasks.core.pacing.StepPacer: the simulator's pacing rules, with explicit wall times (no sleeping).

Times are multiples of 1/16 s (exact in binary floating point): h = 0.25 s, the real-time wait
1/16 s, ticks every h / 4 = 1/16 s as the simulator node's timer. :class:`Sim` calls the pacer as the
node does: after a step it tells the pacer the step was taken and the next state went out.
"""
from __future__ import annotations

import pytest

from jaw_tasks.core.pacing import Answer, StepPacer

H_S = 0.25


WAIT_S = 0.0625


TIMEOUT_S = 2.0


class Sim:
    """The simulator node's calls into the pacer (state out at creation; after each step the next state)."""

    def __init__(self, *, lock_step: bool = False, now_s: float = 0.0) -> None:
        self.pacer = StepPacer(H_S, lock_step=lock_step, realtime_wait_s=WAIT_S, timeout_s=TIMEOUT_S, now_s=now_s)
        self.pacer.state_sent(now_s)
        self.step_times: list[float] = []

    def _step(self, now_s: float) -> None:
        self.pacer.stepped(now_s)
        self.pacer.state_sent(now_s)
        self.step_times.append(now_s)

    def answer(self, now_s: float, for_step: int) -> Answer:
        """Activations for the state before step ``for_step`` arrive at ``now_s``."""
        result = self.pacer.on_answer(now_s, for_step == self.pacer.steps)
        if result is Answer.STEP:
            self._step(now_s)
        return result

    def tick(self, now_s: float) -> bool:
        stepped = self.pacer.on_tick(now_s)
        if stepped:
            self._step(now_s)
        return stepped

    def ticks(self, start_s: float, end_s: float) -> list[float]:
        """Tick every h / 4 from ``start_s`` to ``end_s`` inclusive; return the times that stepped."""
        taken = []
        for k in range(round((end_s - start_s) * 16) + 1):
            now = start_s + k / 16
            if self.tick(now):
                taken.append(now)
        return taken


def test_lock_step_steps_on_the_answer_to_the_current_state_only() -> None:
    sim = Sim(lock_step=True)
    assert sim.answer(0.1, for_step=1) is Answer.IGNORE  # not the current state (t_1 before t_0 was stepped)
    assert sim.pacer.steps == 0 and not sim.pacer.fresh
    assert sim.answer(0.2, for_step=0) is Answer.STEP
    assert sim.answer(0.3, for_step=0) is Answer.IGNORE  # a duplicate of an answered state
    assert sim.answer(5.0, for_step=1) is Answer.STEP  # lock-step does not look at the wall clock
    assert sim.pacer.steps == 2 and sim.pacer.late_steps == 0
    assert sim.step_times == [0.2, 5.0]


def test_lock_step_answer_is_overdue_after_the_timeout_from_when_the_state_went_out() -> None:
    sim = Sim(lock_step=True)
    sim.answer(1.0, for_step=0)  # state 1 out at 1.0
    assert not sim.pacer.overdue(1.0 + TIMEOUT_S)
    assert sim.pacer.overdue(1.0 + TIMEOUT_S + 1 / 16)
    sim.pacer.timeout_s = 4.0  # activation_timeout_s changed while running
    assert not sim.pacer.overdue(1.0 + TIMEOUT_S + 1 / 16)


def test_real_time_wall_clock_starts_at_the_first_answer() -> None:
    sim = Sim()
    assert sim.ticks(0.0, 1.5) == []  # nothing is due before the first answer, however long it takes
    assert sim.answer(1.5, for_step=1) is Answer.KEEP  # a stale answer does not start the clock
    assert sim.pacer.start_s is None
    assert sim.answer(1.75, for_step=0) is Answer.STEP  # step 0 is due when the first answer arrives
    assert sim.pacer.start_s == 1.75 - H_S
    assert sim.pacer.due_s == 1.75 + H_S  # step 1 one h later
    assert sim.pacer.stepping_s(3.0) == 3.0 - 1.75  # stepping time counts from the first step


def test_real_time_only_the_first_answer_can_be_overdue() -> None:
    sim = Sim(now_s=0.5)
    assert not sim.pacer.overdue(0.5 + TIMEOUT_S)
    assert sim.pacer.overdue(0.5 + TIMEOUT_S + 1 / 16)
    sim.answer(1.0, for_step=0)
    assert not sim.pacer.overdue(100.0)  # later answers are late steps, not a timeout


def test_real_time_fresh_answer_waits_for_its_due_time() -> None:
    sim = Sim()
    sim.answer(1.0, for_step=0)  # step 0 at 1.0; step 1 due at 1.25
    assert sim.answer(1.0625, for_step=1) is Answer.KEEP  # early: kept, not stepped
    assert sim.pacer.fresh
    assert sim.ticks(1.125, 1.1875) == []
    assert sim.ticks(1.25, 1.25) == [1.25]  # the first tick at the due time
    assert sim.pacer.late_steps == 0 and not sim.pacer.fresh


def test_real_time_answer_after_its_due_time_steps_at_once() -> None:
    sim = Sim()
    sim.answer(1.0, for_step=0)  # step 1 due at 1.25, held until 1.3125
    assert sim.ticks(1.0625, 1.25) == []
    assert sim.answer(1.28, for_step=1) is Answer.STEP  # between ticks: no waiting for the next one
    assert sim.step_times == [1.0, 1.28] and sim.pacer.late_steps == 0
    assert sim.pacer.due_s == 1.5  # the schedule stays on the wall clock, not on the late answer


def test_real_time_missing_answer_holds_after_the_wait_and_counts_late() -> None:
    sim = Sim()
    sim.answer(1.0, for_step=0)
    assert sim.ticks(1.0625, 1.25 + WAIT_S - 1 / 16) == []  # due at 1.25, waits until 1.3125
    assert sim.ticks(1.3125, 1.3125) == [1.3125]
    assert sim.pacer.late_steps == 1 and sim.pacer.steps == 2


def test_real_time_wait_counts_from_when_the_state_went_out_if_after_the_due_time() -> None:
    sim = Sim()
    sim.answer(1.0, for_step=0)
    sim.pacer.state_sent(1.375)  # the state for step 1 (due 1.25) went out late, e.g. a slow step
    assert sim.ticks(1.375, 1.375) == []  # past due + wait, but its answer has had no time yet
    assert sim.ticks(1.4375, 1.4375) == [1.4375]  # sent + wait
    assert sim.pacer.late_steps == 1


def test_real_time_late_answers_in_bursts_are_counted_exactly() -> None:
    """The controller stalls for steps 1-3 (their answers come too late, then in a burst), answers step 4
    early and step 5 after its due time: exactly three late steps."""
    sim = Sim()
    sim.answer(0.5, for_step=0)  # start: step 0 at 0.5, step k due at 0.5 + k h
    assert sim.ticks(0.5625, 1.375) == [0.8125, 1.0625, 1.3125]  # each step due + wait, held
    assert sim.pacer.late_steps == 3
    for for_step in (1, 2, 3):  # the stalled controller's answers arrive together: stale, kept, not fresh
        assert sim.answer(1.40, for_step) is Answer.KEEP
    assert not sim.pacer.fresh
    assert sim.answer(1.45, for_step=4) is Answer.KEEP  # early for step 4 (due 1.5)
    assert sim.ticks(1.4375, 1.75) == [1.5]
    assert sim.answer(1.8, for_step=5) is Answer.STEP  # step 5 was due at 1.75: at once, not late
    assert sim.pacer.late_steps == 3 and sim.pacer.steps == 6
    assert sim.step_times == [0.5, 0.8125, 1.0625, 1.3125, 1.5, 1.8]


def test_real_time_backlog_is_one_step_per_tick_never_a_burst() -> None:
    """After a stall of the executor several steps are overdue: a tick takes one; the next state's answer
    (or the wait) decides the next, so no step passes an answer that is on its way."""
    sim = Sim()
    sim.answer(0.5, for_step=0)
    sim.answer(0.55, for_step=1)  # fresh for step 1 (due 0.75); then no tick until 3.0
    assert sim.tick(3.0) and sim.pacer.late_steps == 0  # steps 1 .. 10 are all due; one is taken
    assert not sim.tick(3.0)  # the same instant: the new state had no time for an answer
    assert not sim.tick(3.0 + WAIT_S - 1 / 64)
    assert sim.answer(3.03, for_step=2) is Answer.STEP  # overdue: stepped at once
    assert sim.tick(3.03 + WAIT_S) and sim.pacer.late_steps == 1
    assert sim.pacer.steps == 4


@pytest.mark.parametrize('latency_s', [0.0, 0.125, 0.1875])
def test_real_time_prompt_controller_keeps_the_wall_clock_schedule(latency_s: float) -> None:
    """Answers within h of their state: 40 steps, each at its due time start + (k + 1) h, none late."""
    sim = Sim()
    sim.answer(0.0, for_step=0)
    for k in range(1, 40):
        assert sim.answer(sim.step_times[-1] + latency_s, for_step=k) is Answer.KEEP
        sim.ticks(sim.step_times[-1] + 1 / 16, sim.step_times[-1] + H_S)
    assert sim.step_times == [k * H_S for k in range(40)]
    assert sim.pacer.late_steps == 0


def test_real_time_stale_answer_after_a_fresh_one_makes_the_step_late() -> None:
    """The activations kept are the last that arrived: a stale answer after the fresh one replaces them,
    so the step applies stale activations and counts as late."""
    sim = Sim()
    sim.answer(1.0, for_step=0)
    assert sim.answer(1.0625, for_step=1) is Answer.KEEP and sim.pacer.fresh
    assert sim.answer(1.125, for_step=0) is Answer.KEEP and not sim.pacer.fresh  # e.g. a second controller
    assert sim.ticks(1.1875, 1.3125) == [1.3125]
    assert sim.pacer.late_steps == 1


def test_would_hold_says_without_counting_whether_the_tick_takes_a_late_step() -> None:
    """Real time, no answer after the first: every tick's would_hold equals 'this tick steps late'."""
    sim = Sim()
    assert not sim.pacer.would_hold(100.0)  # before the first answer nothing is due
    sim.answer(0.0, for_step=0)  # starts the wall clock; step 0 is taken at once
    for k in range(1, 64):
        now = k / 16
        late_before, expected = sim.pacer.late_steps, sim.pacer.would_hold(now)
        assert sim.pacer.late_steps == late_before  # asking counts nothing
        assert sim.tick(now) == expected and sim.pacer.late_steps == late_before + expected
    assert sim.pacer.late_steps > 10
