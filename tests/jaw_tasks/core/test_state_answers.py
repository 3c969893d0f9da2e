"""jaw_tasks.core.state_answers: the newest state answered, stale ones dropped and counted from the stamps."""
from __future__ import annotations

import math

from jaw_tasks.core.state_answers import StateAnswers

H_S = 1e-3


def test_a_backlog_is_answered_by_its_newest_state_and_the_rest_counted_dropped() -> None:
    answers = StateAnswers(H_S)
    assert math.isnan(answers.answer_rate) and answers.sent_states == 0
    assert answers.offer(0.0)
    answers.answered()
    # states 1..49 arrive while the controller computes; its reader keeps the newest: 49 arrives alone
    assert answers.offer(49 * H_S)
    answers.answered()
    assert (answers.sent_states, answers.answered_states, answers.dropped_states) == (50, 2, 48)
    assert answers.answer_rate == 2 / 50
    assert not answers.offer(30 * H_S) and not answers.offer(49 * H_S)  # stale, and a repeat: never answered
    assert answers.stale_states == 2 and answers.sent_states == 50
    values = answers.diagnostics()
    assert values == {'states_sent': '50', 'states_answered': '2', 'states_dropped': '48', 'answer_rate': repr(0.04)}


def test_in_order_states_are_all_answered() -> None:
    answers = StateAnswers(H_S)
    for i in range(1000):
        assert answers.offer(i * H_S)  # i h rounds back to i whatever the float rounding
        answers.answered()
    assert answers.answer_rate == 1.0 and answers.dropped_states == 0 and answers.stale_states == 0
