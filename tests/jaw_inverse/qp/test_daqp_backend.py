"""jaw_inverse.qp.daqp_backend: warm starts save iterations, the iteration limit is reported."""
from __future__ import annotations

import numpy as np

from jaw_inverse.qp.registry import make_solver
from tests.support.qp_cases import (
    N,
    _random_problem,
    _run_sequence,
    _sequence,
)


def test_daqp_warm_start_saves_iterations() -> None:
    problems = _sequence(200)
    iterations = {mode: np.mean([s.iterations for s in _run_sequence('daqp', problems, mode)])
                  for mode in ('hot', 'warm', 'cold')}
    assert iterations['hot'] < 0.5 * iterations['cold']
    assert iterations['warm'] < 0.5 * iterations['cold']


def test_daqp_iteration_limit_is_reported() -> None:
    solution = make_solver('daqp', N, iter_limit=1).solve(_random_problem(
        np.random.default_rng(0), 7))
    assert not solution.found and solution.status == 'max_iter'
    assert solution.extras['backend_status'] == -4
