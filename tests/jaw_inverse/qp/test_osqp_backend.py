"""jaw_inverse.qp.osqp_backend: osqp's own statuses, warm sequences, iteration limit, refinement."""
from __future__ import annotations

import numpy as np
import pytest

from jaw_inverse.qp.registry import make_solver
from tests.support.qp_cases import (
    SOLVED,
    N,
    _bvls,
    _random_problem,
    _run_sequence,
    _sequence,
)


def test_plain_osqp_status_is_osqps_own(record_property: pytest.RecordProperty) -> None:
    problem = _random_problem(np.random.default_rng(3), 7)
    solution = make_solver('osqp', N).solve(problem)
    record_property('osqp_err', float(np.max(np.abs(solution.x - _bvls(problem)))))
    expected = {'solved': 'optimal', 'solved inaccurate': 'optimal_inaccurate',
                'maximum iterations reached': 'max_iter'}
    assert solution.status == expected[solution.extras['backend_status']]


def test_osqp_warm_sequence_reports_statuses() -> None:
    problems = _sequence(100)
    runs = {mode: _run_sequence('osqp', problems, mode) for mode in ('hot', 'cold')}
    for mode, solutions in runs.items():
        # Every step converges to osqp's tolerances on this sequence (measured: 100 of 100 'solved').
        assert [s.extras['backend_status'] for s in solutions] == ['solved'] * len(problems), mode
        assert all(s.status == 'optimal' and s.found for s in solutions), mode
        # 'optimal' is osqp's criterion, not exactness: within 5e-3 of BVLS (measured 2e-4 cold,
        # 5e-4 hot); bounds (primal residual) and complementarity hold to 1e-6.
        for k in (0, 50, 99):
            np.testing.assert_allclose(solutions[k].x, _bvls(problems[k]), rtol=0, atol=5e-3)
        residuals = np.array([tuple(s.kkt_residuals(p)) for s, p in zip(solutions, problems)])
        assert residuals[:, 0].max() < 1e-6 and residuals[:, 2].max() < 1e-6, residuals.max(axis=0)
    # Starting from the previous step's (x, z) saves ADMM iterations (measured 181 vs 433 on average).
    iterations = {mode: np.mean([s.iterations for s in runs[mode]]) for mode in runs}
    assert iterations['hot'] < 0.7 * iterations['cold'], iterations


def test_osqp_max_iter_is_reported() -> None:
    solved = SOLVED['mixed']
    solution = make_solver('osqp', 3, max_iter=1).solve(solved.problem)
    assert not solution.found and solution.status == 'max_iter'
    assert solution.extras['backend_status'] == 'maximum iterations reached'
    assert np.isfinite(solution.x).all() and np.any(solution.x != 0.0)  # osqp's iterate
    assert not solution.is_optimal(solved.problem)


def test_refinement_repairs_an_unconverged_osqp() -> None:
    solved = SOLVED['mixed']
    solution = make_solver('osqp_refined', 3, max_iter=1).solve(solved.problem)
    assert solution.extras['backend_status'] == 'maximum iterations reached'
    assert solution.found
    np.testing.assert_allclose(solution.x, solved.x, rtol=0, atol=1e-14)


def test_refinement_failure_is_reported() -> None:
    problem = _random_problem(np.random.default_rng(1), 7)
    # From osqp's first iterate one active-set iteration is not enough.
    solution = make_solver('osqp_refined', N, max_iter=1, max_refine_iter=1).solve(problem)
    assert solution.status == 'refinement_failed' and not solution.found
    assert solution.extras['refine_iterations'] == 1
    assert np.all(solution.x >= problem.lb) and np.all(solution.x <= problem.ub)
