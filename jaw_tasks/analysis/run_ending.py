"""How a graph run ended, read from its bag alone: steps, late steps, the stop, the answer rate.

Every count comes from what the bag holds, never from a node's last periodic report: steps are
the ``/jaw/muscles`` messages (one per step), late steps the ``/jaw/simulator/late_steps`` marks
(one per step that held the previous activations). The simulator's final
``/jaw/simulator/diagnostics`` (``final: True``) says how it ended (``finished``, ``failed``,
``stopped`` by the controller or its plausibility monitor, ``interrupted``) and at which time; the
controller's ERROR on ``/jaw/inverse/diagnostics`` says why it stopped; its last answer carries the
answer counts (``states_sent``, ``states_answered``, ``answer_rate``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from jaw_tasks.bag.reader import BagContents
from jaw_tasks.wire.diagnostics import ERROR, diagnostics_from_cdr
from jaw_tasks.wire.messages import DIAGNOSTICS, MUSCLES, SIM_DIAGNOSTICS, SIM_LATE_STEPS

__all__ = ['RunEnding', 'run_ending']


@dataclass(frozen=True)
class RunEnding:
    """How a run ended (see the module doc).

    Attributes
    ----------
    steps : int
        Steps recorded (``/jaw/muscles`` messages).
    late_steps : int
        Late-step marks recorded.
    ending : str
        The simulator's final diagnostics' ``ending`` (``finished``, ``failed``, ``stopped``,
        ``interrupted``), or ``'unknown'`` if the bag holds none (its simulator was killed).
    stopped_at_s : float or None
        Sim time the simulator had reached when it ended other than ``finished``, s.
    reason : str
        Why it did not finish: the simulator's final message ('' if finished).
    controller_stop : str
        The controller's ERROR message ('' if it never stopped).
    states_sent, states_answered : int
        The controller's counts in its last diagnostics (0 if none carries them).
    answer_rate : float
        ``states_answered / states_sent`` (nan without counts).
    """

    steps: int
    late_steps: int
    ending: str
    stopped_at_s: float | None
    reason: str
    controller_stop: str
    states_sent: int
    states_answered: int
    answer_rate: float

    @property
    def complete(self) -> bool:
        """The simulator finished its run."""
        return self.ending == 'finished'

    def as_dict(self) -> dict[str, object]:
        """Plain values (summary.json; ``reason`` as ``ending_message``): SI units, ``None`` where none applies."""
        return {'steps': self.steps, 'late_steps': self.late_steps, 'ending': self.ending,
                'stopped_at_s': self.stopped_at_s, 'ending_message': self.reason,
                'controller_stop': self.controller_stop,
                'states_sent': self.states_sent, 'states_answered': self.states_answered,
                'answer_rate': None if math.isnan(self.answer_rate) else self.answer_rate}


def run_ending(contents: BagContents) -> RunEnding:
    """How the run recorded in ``contents`` ended (see the module doc)."""
    final = next((d for d in (diagnostics_from_cdr(r.data) for r in reversed(contents.records.get(SIM_DIAGNOSTICS, ())))
                  if d.values.get('final') == 'True'), None)
    ending = final.values.get('ending', 'unknown') if final is not None else 'unknown'
    stopped_at = float(final.values['stopped_at_s']) if final is not None and ending != 'finished' else None
    controller = [diagnostics_from_cdr(r.data) for r in contents.records.get(DIAGNOSTICS, ())]
    stop = next((d for d in controller if d.level == ERROR), None)
    counted = next((d.values for d in reversed(controller) if 'states_sent' in d.values), {})
    sent, answered = int(counted.get('states_sent', 0)), int(counted.get('states_answered', 0))
    return RunEnding(
        steps=len(contents.records.get(MUSCLES, ())), late_steps=len(contents.records.get(SIM_LATE_STEPS, ())),
        ending=ending,
        stopped_at_s=stopped_at, reason='' if ending == 'finished' else final.message if final else
        'the bag holds no final simulator diagnostics (its simulator did not end cleanly)',
        controller_stop=stop.message if stop is not None else '',
        states_sent=sent, states_answered=answered, answer_rate=answered / sent if sent else float('nan'))
