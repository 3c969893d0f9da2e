"""Latency compensation: the controller answers for the step at which its activations will be applied.

An answer to the state at ``t_i`` that reaches the simulator ``n`` steps late is applied at the
step from ``t_{i+n}``; meanwhile the simulator applies the activations already in effect. A
controller that knows ``n`` predicts the state at ``t_{i+n}`` with its own model and those
activations, and tracks the target of that step (:class:`LatencyCompensator`). Without it the
late answer drives the jaw towards a target that is already ``n`` steps old, from a state that
is no longer the jaw's; in bursts of late answers at a chase time of one step the loop spins up
(docs/motion_capture.md).

Where ``n`` comes from:

* a known, fixed delay (:class:`ActuationDelay`: the answer to the state at ``t_i`` is applied at
  the step from ``t_{i+d}``; the simulator node's ``actuation_delay_steps`` models one in
  lock-step, deterministically);
* in real time, measured (:class:`MeasuredLag`): the simulator steps on a wall-clock grid, which
  the controller reads from the arrival times of the states; how many steps the simulator had
  already taken when the previous answer went out predicts the next answer's lag (bursts of late
  answers last many steps, as the library loop's ``run_stream(..., compensate_latency=True)``
  assumes).
"""
from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from jaw_sim.config import check_range
from jaw_sim.fused import FusedSimulator
from jaw_sim.model import JawModel
from jaw_sim.simulator import Simulator
from jaw_sim.state import JawState

Array = NDArray[np.float64]

__all__ = ['MAX_LAG_STEPS', 'ActuationDelay', 'LatencyCompensator', 'MeasuredLag']

#: Largest measured lag compensated, steps: a controller further behind than this is not caught
#: up by predicting (its prediction error grows with every step), and it is reported as late.
MAX_LAG_STEPS = 2


class LatencyCompensator:
    """Predicts the state at the step an answer will be applied, with the controller's model.

    Parameters
    ----------
    model : JawModel
        The controller's model (its own, which may differ from the patient's).
    h_s : float
        Time step, s.
    fused : bool
        Predict with :class:`jaw_sim.fused.FusedSimulator` (one compiled call per step; the real-time
        controller's choice) or the reference :class:`jaw_sim.simulator.Simulator`.
    """

    def __init__(self, model: JawModel, h_s: float, fused: bool = True) -> None:
        self.h_s = h_s
        self._com_b = model.com_body_m
        self._predictor = (FusedSimulator if fused else Simulator)(model, h_s)
        #: Answers given for a later step than their state's.
        self.compensated_steps = 0

    def warm_up(self) -> None:
        """Compile the predictor's kernels now (a real-time controller's first answer is then on time)."""
        self._predictor.warm_up()

    def predict(self, state: JawState, in_effect: Sequence[Array]) -> JawState:
        """``state`` stepped once with each of ``in_effect`` (the activations applied meanwhile), in order.

        The result is the state as a controller receives it (:meth:`jaw_sim.state.JawState.as_received`),
        so that the answer to it is the answer the controller would give to that state's message.
        Counts a compensated step if ``in_effect`` is not empty (then returns ``state`` unchanged).
        """
        if not in_effect:
            return state
        self._predictor.reset(state)
        for activations in in_effect:
            self._predictor.step(activations)
        self.compensated_steps += 1
        return self._predictor.state.as_received(self._com_b)


class ActuationDelay:
    """A fixed delay of ``steps`` between an answer and its application.

    :meth:`push` takes the answer to the state at ``t_i`` and returns the activations applied at
    the step from ``t_i``: the answer to ``t_{i-steps}``, or ``initial`` before there is one.
    :attr:`pending` are the answers pushed but not yet applied (what is in effect at the next
    ``steps`` steps), oldest first.

    Parameters
    ----------
    steps : int
        Delay, steps (0: none).
    initial : (n_activations,)
        Activations applied before the first delayed answer.
    """

    def __init__(self, steps: int, initial: Array) -> None:
        self.steps = int(check_range('actuation_delay_steps', steps, 0, 1000))
        self._queue: deque[Array] = deque([np.asarray(initial, dtype=float)] * self.steps)

    def push(self, activations: Array) -> Array:
        """The answer to the current state in; the activations to apply at its step out."""
        self._queue.append(np.asarray(activations, dtype=float))
        return self._queue.popleft()

    @property
    def pending(self) -> list[Array]:
        """Answers in the queue, oldest first (applied at the next ``steps`` steps)."""
        return list(self._queue)


class MeasuredLag:
    """Real time: by how many steps an answer comes too late, from wall-clock times (no ROS, testable).

    The simulator (:class:`jaw_tasks.core.pacing.StepPacer`) publishes the state at ``t_k`` when it
    takes the step before, on the grid ``start + t_k`` or later, never earlier. The least of
    ``arrival - t_k`` over the states received is ``start`` plus the least transport delay (the
    state at 0, sent before the grid starts, is skipped). The step from ``t_i`` is due at
    ``start + t_i + h`` and waits ``wait_s`` for its answer, counted from the due time or from when
    the state went out if that was later (here: when it arrived, which also covers a simulator
    that is behind its grid). An answer sent after that deadline missed the step from ``t_i``; it
    is applied at the next step, or later by a step per ``h`` it was later still:
    ``1 + floor(over / h)`` steps, at most :data:`MAX_LAG_STEPS`.

    Parameters
    ----------
    h_s : float
        Time step, s.
    wait_s : float
        How long the simulator waits for a due step's answer (its ``realtime_wait_s``), s.
    """

    def __init__(self, h_s: float, wait_s: float) -> None:
        self.h_s = h_s
        self.wait_s = check_range('wait_s', wait_s, 0.0, 1.0)
        self._least_s = math.inf
        self._arrived_s = math.nan  # wall time the latest state arrived
        #: Steps the latest answer missed (see the class doc); the prediction for the next one.
        self.last_steps = 0

    def state_received(self, t_s: float, now_s: float) -> None:
        """The state at sim time ``t_s`` arrived at wall time ``now_s`` (monotonic, s); it is answered next."""
        self._arrived_s = now_s
        if t_s > 0:
            self._least_s = min(self._least_s, now_s - t_s)

    def answered(self, t_s: float, now_s: float) -> int:
        """The answer to the latest state received (at ``t_s``) went out at ``now_s``; returns the steps it missed."""
        if math.isinf(self._least_s):
            return 0
        deadline_s = max(self._least_s + t_s + self.h_s, self._arrived_s) + self.wait_s
        over_s = now_s - deadline_s
        self.last_steps = 0 if over_s <= 0 else min(1 + math.floor(over_s / self.h_s), MAX_LAG_STEPS)
        return self.last_steps


class AnswerAhead:
    """The controller node's latency compensation: which step to answer for, and the state there.

    Each answer is for the step ``steps_ahead()`` after its state's: the fixed ``delay_steps`` plus,
    in real time with ``measure``, the lag the previous answer measured (:class:`MeasuredLag`). The
    state there is predicted with the activations in effect meanwhile: the last ``delay_steps``
    answers (as :class:`ActuationDelay` applies them), then the latest answer.

    Parameters
    ----------
    model : JawModel
        The controller's model.
    h_s : float
        Time step, s.
    delay_steps : int
        Known delay between an answer and its application, steps (0: none).
    measure : bool
        Measure the lag from wall-clock times (real time only; in lock-step nothing is late).
    wait_s : float
        The simulator's ``realtime_wait_s``, s (:class:`MeasuredLag`).
    """

    def __init__(self, model: JawModel, h_s: float, *, delay_steps: int = 0, measure: bool = False,
                 wait_s: float = 1e-3) -> None:
        self.compensator = LatencyCompensator(model, h_s)
        self.compensator.warm_up()  # compiled before the graph starts
        self._answers = ActuationDelay(delay_steps, np.zeros(model.n_activations))
        self._latest = np.zeros(model.n_activations)
        self.lag = MeasuredLag(h_s, wait_s) if measure else None

    def state_received(self, t_s: float, now_s: float) -> None:
        """A state at sim time ``t_s`` arrived at wall time ``now_s`` (monotonic, s)."""
        if self.lag is not None:
            self.lag.state_received(t_s, now_s)

    def steps_ahead(self) -> int:
        """Steps after its state's at which the next answer will be applied."""
        return self._answers.steps + (self.lag.last_steps if self.lag is not None else 0)

    def predict(self, state: JawState, steps: int) -> JawState:
        """The state ``steps`` steps after ``state`` (``steps`` from :meth:`steps_ahead`), as received."""
        pending = self._answers.pending
        return self.compensator.predict(state, (pending + [self._latest] * steps)[:steps])

    def answered(self, t_s: float, activations: Array, now_s: float) -> None:
        """The answer to the state at ``t_s`` went out at wall time ``now_s``."""
        self._answers.push(activations)
        self._latest = np.asarray(activations, dtype=float)
        if self.lag is not None:
            self.lag.answered(t_s, now_s)

    def diagnostics(self) -> dict[str, str]:
        """Values for the controller's diagnostics.

        ``latency.steps_ahead`` (of the next answer), ``latency.compensated_steps`` and, measured,
        ``latency.measured_steps`` (missed by the latest answer).
        """
        values = {'latency.steps_ahead': str(self.steps_ahead()),
                  'latency.compensated_steps': str(self.compensator.compensated_steps)}
        if self.lag is not None:
            values['latency.measured_steps'] = str(self.lag.last_steps)
        return values
