"""Which states the controller answers: the newest only, the stale ones dropped and counted.

The simulator publishes one state per step, stamped ``i h`` from ``t = 0``. In real time only the
newest state matters: an answer to an older one would be applied to a step it was not computed
for. :class:`StateAnswers` is the controller node's bookkeeping without ROS: each state that
arrives is offered (:meth:`~StateAnswers.offer`); one not newer than the newest offered so far
is stale (dropped); a state replaced by a newer one before it was answered is dropped too
(:meth:`~StateAnswers.answered` counts the answer). States the middleware itself dropped (a
reader that keeps only the newest, as the controller's does in real time) never arrive: they are
counted from the stamps, so ``sent = index of the newest state + 1`` and ``dropped = sent -
answered``. In lock-step every state is answered in order, and the counts say so.
"""
from __future__ import annotations

__all__ = ['StateAnswers']


class StateAnswers:
    """Counts of the states sent, answered and dropped (see the module doc).

    Parameters
    ----------
    h_s : float
        Step, s: state ``i`` is stamped ``i h_s``.
    """

    def __init__(self, h_s: float) -> None:
        self.h_s = h_s
        #: Answers given.
        self.answered_states = 0
        #: Stale states that arrived (not newer than the newest before them) and were ignored.
        self.stale_states = 0
        self._newest = -1  # index of the newest state offered (-1: none)

    def index(self, t_s: float) -> int:
        """Step index of the state stamped ``t_s``."""
        return round(t_s / self.h_s)

    def offer(self, t_s: float) -> bool:
        """A state stamped ``t_s`` arrived: True if it is the newest so far (to answer), False if stale."""
        i = self.index(t_s)
        if i <= self._newest:
            self.stale_states += 1
            return False
        self._newest = i
        return True

    def answered(self) -> None:
        """The newest state offered was answered."""
        self.answered_states += 1

    @property
    def sent_states(self) -> int:
        """States the simulator has sent, by the newest stamp seen (0 before the first)."""
        return self._newest + 1

    @property
    def dropped_states(self) -> int:
        """States sent that were not answered (replaced by a newer one, or never delivered)."""
        return self.sent_states - self.answered_states

    @property
    def answer_rate(self) -> float:
        """Answered / sent (nan before the first state)."""
        return self.answered_states / self.sent_states if self.sent_states else float('nan')

    def diagnostics(self) -> dict[str, str]:
        """The counts as ``/jaw/inverse/diagnostics`` values."""
        return {'states_sent': str(self.sent_states), 'states_answered': str(self.answered_states),
                'states_dropped': str(self.dropped_states), 'answer_rate': repr(self.answer_rate)}
