"""When the simulator takes its next step: lock-step on answers, or real time on the wall clock.

:class:`StepPacer` is the simulator node's pacing state machine without ROS: the node tells it
when a state went out (:meth:`~StepPacer.state_sent`), when activations arrived
(:meth:`~StepPacer.on_answer`) and when its wall-clock timer ticked (:meth:`~StepPacer.on_tick`),
always with the wall time ``now_s`` (monotonic, s), and it answers whether to step now. Driven by
explicit times, it is tested without sleeping (``tests/jaw_tasks/core/test_pacing.py``).

Lock-step: the state at ``t_i`` is stepped as soon as the activations stamped ``t_i`` arrive;
any other answer is ignored; no answer within ``timeout_s`` of the state going out is overdue.

Real time: step ``i`` is due at ``start + (i + 1) h``, where the wall clock starts when the first
answer arrives (so step 0 is due then: start-up and the first answer's latency are not counted
against the graph). A due step with the answer to its state already there is taken at the first
tick; an answer that arrives after its step was due takes the step at once. Without an answer the
step waits ``realtime_wait_s`` (from the due time, or from when the state went out if that was
later), then holds the previous activations and counts as late (:attr:`~StepPacer.late_steps`).
At most one step per tick, never a burst: rclpy's EventsExecutor runs a due timer before messages
already queued, so a burst would step past answers that have arrived. Before the first answer,
waiting longer than ``timeout_s`` is overdue. :meth:`~StepPacer.would_hold` says, without counting,
whether a tick would take a late step (the simulator then first looks whether the controller stopped).
"""
from __future__ import annotations

import enum
import math

__all__ = ['Answer', 'StepPacer']


class Answer(enum.Enum):
    """What the simulator does with activations that arrived (:meth:`StepPacer.on_answer`)."""

    #: Drop them (lock-step: they do not answer the current state).
    IGNORE = 'ignore'
    #: Keep them as the activations to apply, but do not step yet (real time: not due, or stale).
    KEEP = 'keep'
    #: Keep them and take the step now.
    STEP = 'step'


class StepPacer:
    """The simulator's step pacing, driven by explicit wall times (see the module doc).

    Parameters
    ----------
    h_s : float
        Time step, s (real time: one step per ``h_s`` of wall time).
    lock_step : bool
        Step on answers (True) or on the wall clock (False).
    realtime_wait_s : float
        Real time: how long a due step waits for the answer to its state, s.
    timeout_s : float
        Lock-step: wall time an answer may take, s; real time: the first answer. May be changed
        while running (the node's ``activation_timeout_s``).
    now_s : float
        Wall time of creation, s (the waiting time of the first state counts from here until it
        is sent).
    """

    def __init__(self, h_s: float, *, lock_step: bool, realtime_wait_s: float, timeout_s: float,
                 now_s: float) -> None:
        self.h_s = h_s
        self.lock_step = lock_step
        self.realtime_wait_s = realtime_wait_s
        self.timeout_s = timeout_s
        #: Steps taken.
        self.steps = 0
        #: Real time: steps taken without an answer to their state (previous activations held).
        self.late_steps = 0
        #: The activations kept answer the current state.
        self.fresh = False
        #: Real time: wall time at which step 0 was due less one step (None before the first answer), s.
        self.start_s: float | None = None
        #: Wall time of the first step, s (None before it).
        self.first_step_s: float | None = None
        self._sent_s = now_s

    @property
    def due_s(self) -> float:
        """Real time: wall time at which the next step is due, s (infinite before the first answer)."""
        return math.inf if self.start_s is None else self.start_s + (self.steps + 1) * self.h_s

    def state_sent(self, now_s: float) -> None:
        """The current state went out at ``now_s`` (its answer is awaited from then)."""
        self._sent_s = now_s

    def on_answer(self, now_s: float, current: bool) -> Answer:
        """Activations arrived at ``now_s``; ``current``: they answer the current state.

        Real time: the first current answer starts the wall clock (step 0 is due at once).
        """
        if self.lock_step:
            if not current:
                return Answer.IGNORE
            self.fresh = True
            return Answer.STEP
        self.fresh = current
        if current and self.start_s is None:
            self.start_s = now_s - self.h_s
        return Answer.STEP if current and now_s >= self.due_s else Answer.KEEP

    def on_tick(self, now_s: float) -> bool:
        """Real time: whether the wall-clock tick at ``now_s`` takes the next step (counted late if not fresh)."""
        due = self.due_s
        if now_s < due or not (self.fresh or now_s >= max(due, self._sent_s) + self.realtime_wait_s):
            return False
        self.late_steps += not self.fresh
        return True

    def would_hold(self, now_s: float) -> bool:
        """Real time: whether a tick at ``now_s`` would take a late step (the previous activations held).

        Counts nothing: the simulator asks it before :meth:`on_tick` to look for a stop first.
        """
        due = self.due_s
        return not self.fresh and now_s >= max(due, self._sent_s) + self.realtime_wait_s

    def overdue(self, now_s: float) -> bool:
        """Whether the answer awaited at ``now_s`` is later than ``timeout_s`` (real time: only the first)."""
        waiting = now_s - self._sent_s > self.timeout_s
        return waiting if self.lock_step else waiting and self.start_s is None

    def stepped(self, now_s: float) -> None:
        """A step was taken at ``now_s``: the kept activations no longer answer the (new) state."""
        if self.first_step_s is None:
            self.first_step_s = now_s
        self.steps += 1
        self.fresh = False

    def stepping_s(self, now_s: float) -> float:
        """Wall time from the first step to ``now_s``, s (0 before the first step)."""
        return 0.0 if self.first_step_s is None else now_s - self.first_step_s
