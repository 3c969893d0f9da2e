"""jaw_tasks.ros.lockstep_pair: the yardstick pair exchanges the graph's message sizes in lock-step."""
from __future__ import annotations

import numpy as np
import pytest

from jaw_sim.model import build_model
from jaw_sim.state import JawState
from jaw_tasks.wire import messages as m


def test_the_pair_exchanges_messages_of_the_graphs_sizes() -> None:
    from jaw_tasks.ros.lockstep_pair import answer_message, state_message

    model = build_model()
    state = JawState(np.eye(3), np.array([0.01, 0.02, 0.03]), np.ones(3), np.ones(3), 1.234)
    graph_state = m.odometry_cdr(state, model.com_body_m, m.to_ns(state.t_s))
    graph_answer = m.activations_cdr(model.activation_names, np.full(model.n_activations, 0.3), 7)
    assert len(state_message()) == len(graph_state)
    assert len(answer_message()) == len(graph_answer)
    assert m.activations_from_cdr(bytes(answer_message()), model.activation_names)[0] == 0


@pytest.mark.ros
@pytest.mark.parametrize('processes', [False, pytest.param(True, marks=pytest.mark.slow)])
def test_every_state_is_answered_in_order(processes: bool) -> None:
    from jaw_tasks.ros.lockstep_pair import run_pair

    # the simulator fails on an answer that is not to its current state, so 300 steps are 300 round trips in order
    run = run_pair(300, processes=processes, timeout_s=60)
    assert run.steps == 300
    assert 0 < run.step_time_s < 0.1
