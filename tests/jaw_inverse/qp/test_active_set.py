"""jaw_inverse.qp.active_set: the compiled box QP reports its iteration limit and saves iterations from a hot start."""
from __future__ import annotations

import numpy as np

from jaw_inverse.qp.registry import make_solver
from tests.support.qp_cases import (
    N,
    _random_problem,
    _run_sequence,
    _sequence,
)


def test_active_set_iteration_limit_is_reported() -> None:
    problem = _random_problem(np.random.default_rng(0), 7)
    solution = make_solver('active_set', N, max_iter=1).solve(problem)
    assert not solution.found and solution.status == 'max_iter' and solution.iterations == 1
    assert solution.extras['backend_status'] == -4
    assert np.all(solution.x >= problem.lb) and np.all(solution.x <= problem.ub)  # its feasible iterate
    assert not solution.is_optimal(problem)
    assert make_solver('active_set', N).solve(problem).is_optimal(problem)


def test_active_set_hot_start_saves_iterations() -> None:
    problems = _sequence(200)
    hot = _run_sequence('active_set', problems, 'hot')
    cold = _run_sequence('active_set', problems, 'cold')
    assert np.median([s.iterations for s in hot]) < np.median([s.iterations for s in cold])
