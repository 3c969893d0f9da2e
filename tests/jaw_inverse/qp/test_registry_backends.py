"""Every QP backend against hand-solved problems and BVLS (scipy), warm starts, statuses and errors."""
from __future__ import annotations

import numpy as np
import pytest

from jaw_inverse.errors import (
    InverseError,
    ProblemError,
    SolverError,
)
from jaw_inverse.qp.problem import STATUSES, BoxQP
from jaw_inverse.qp.registry import SOLVERS, make_solver
from tests.support.qp_cases import (
    SOLVED,
    N,
    _bvls,
    _random_problem,
    _run_sequence,
    _sequence,
)

EXACT = ('daqp', 'osqp_refined', 'active_set')


@pytest.mark.parametrize('case', sorted(SOLVED))
@pytest.mark.parametrize('name', sorted(SOLVERS))
def test_hand_solved(name: str, case: str) -> None:
    solved = SOLVED[case]
    solver = make_solver(name, solved.problem.n)
    # osqp stops at its tolerances (eps 1e-8 relative to |P x|, |q|, |z|, all O(1) here).
    tol = 1e-12 if name in EXACT else 1e-6
    for warm_start in (None, solved.x + 0.1):
        solution = solver.solve(solved.problem, warm_start=warm_start)
        assert solution.found and solution.status == 'optimal'
        assert solution.solver == name
        np.testing.assert_allclose(solution.x, solved.x, rtol=0, atol=tol)
        np.testing.assert_allclose(solution.z, solved.z, rtol=0, atol=tol)
        assert solution.is_optimal(solved.problem, tol=10 * tol)


@pytest.mark.parametrize('rows', [6, 7])
def test_random_ill_conditioned_match_bvls(rows: int,
                                           record_property: pytest.RecordProperty) -> None:
    rng = np.random.default_rng(rows)
    problems = [_random_problem(rng, rows) for _ in range(40)]
    conds = [np.linalg.cond(p.P) for p in problems]
    assert 1e5 < np.median(conds) < 1e9  # shaped like the controller's QP
    references = [_bvls(p) for p in problems]
    for name in SOLVERS:
        solver = make_solver(name, N)
        solutions = [solver.solve(p) for p in problems]
        errors = [np.max(np.abs(s.x - r)) for s, r in zip(solutions, references)]
        record_property(f'{name}_max_err', max(errors))
        for solution in solutions:
            assert solution.status in STATUSES
            assert solution.found == (solution.status == 'optimal')
        if name in EXACT:
            assert all(s.found for s in solutions)
            assert max(errors) < 1e-9  # measured: below 1e-11
            assert max(max(s.kkt_residuals(p)) for s, p in zip(solutions, problems)) < 1e-8
        else:
            assert all(np.isfinite(s.x).all() for s in solutions)  # never NaN or replaced


@pytest.mark.parametrize('name', EXACT)
def test_warm_started_sequence_equals_cold(name: str) -> None:
    problems = _sequence(300)
    runs = {mode: _run_sequence(name, problems, mode) for mode in ('hot', 'warm', 'cold')}
    for mode, solutions in runs.items():
        assert all(s.found for s in solutions), mode
        for cold, other in zip(runs['cold'], solutions):
            np.testing.assert_allclose(other.x, cold.x, rtol=0, atol=1e-10)
    for k in (0, 150, 299):
        np.testing.assert_allclose(runs['hot'][k].x, _bvls(problems[k]), rtol=0, atol=1e-9)
    active_changes = sum(np.any((a.x > 0.5) != (b.x > 0.5))
                         for a, b in zip(runs['cold'], runs['cold'][1:]))
    assert active_changes > 0  # the sequence does exercise changes of the active set


@pytest.mark.parametrize('name', sorted(SOLVERS))
def test_validation_can_be_switched_off(name: str) -> None:
    # Valid input: switching the checks off changes nothing, bit for bit.
    for solved in SOLVED.values():
        checked = make_solver(name, solved.problem.n).solve(solved.problem)
        unchecked = make_solver(name, solved.problem.n, validate=False).solve(solved.problem)
        assert checked.status == unchecked.status == 'optimal'
        np.testing.assert_array_equal(unchecked.x, checked.x)
        np.testing.assert_array_equal(unchecked.z, checked.z)
    # Invalid input (an asymmetric P, interior optimum) reaches the backend as it is, and each
    # backend reads it its own way: daqp minimises 1/2 x^T P x + q^T x (the symmetric part of P),
    # osqp reads the upper triangle, osqp_refined refines osqp's iterate with the lower triangle's
    # Newton step and lands on neither, still saying 'optimal'. Hence validation is on by default.
    P = 2.0 * np.eye(5)
    P[0, 1] += 0.5
    problem = BoxQP(P, -np.arange(1.0, 6.0), np.full(5, -10.0), np.full(5, 10.0))
    with pytest.raises(ProblemError, match=r'^P must be symmetric'):
        make_solver(name, 5).solve(problem)
    solution = make_solver(name, 5, validate=False).solve(problem)
    assert solution.status == 'optimal' and solution.found
    x_symmetric = np.linalg.solve((P + P.T) / 2, -problem.q)
    x_upper = np.linalg.solve(np.triu(P) + np.triu(P, 1).T, -problem.q)
    if name == 'daqp':
        np.testing.assert_allclose(solution.x, x_symmetric, rtol=0, atol=1e-12)
    elif name == 'osqp':
        np.testing.assert_allclose(solution.x, x_upper, rtol=0, atol=1e-6)  # measured 7e-9
    elif name == 'active_set':  # factorises its own reading of P: none of the three optima (measured 2.5 off)
        x_lower = np.linalg.solve(np.tril(P) + np.tril(P, -1).T, -problem.q)
        assert min(np.abs(solution.x - x).max() for x in (x_symmetric, x_upper, x_lower)) > 1.0
    else:
        assert solution.extras['refine_iterations'] == 1
        assert min(np.abs(solution.x - x).max() for x in (x_symmetric, x_upper)) > 0.05  # measured 0.067


@pytest.mark.parametrize('name', sorted(SOLVERS))
def test_indefinite_p_is_non_convex(name: str) -> None:
    indefinite = BoxQP(np.diag([1.0, -1.0]), [0.5, 0.2], np.zeros(2), np.ones(2))
    solver = make_solver(name, 2)
    solution = solver.solve(indefinite)
    assert solution.status == 'non_convex' and not solution.found
    assert np.isnan(solution.x).all()  # no iterate exists: not zeros, not the old answer
    # The solver is still usable, and solves the next (valid) problem.
    solved = SOLVED['upper']
    np.testing.assert_allclose(solver.solve(solved.problem).x, solved.x, atol=1e-6)


def test_solver_error_carries_the_solution() -> None:
    solution = make_solver('osqp', 3, max_iter=1).solve(SOLVED['mixed'].problem)
    error = SolverError(f'osqp failed: {solution.status}', solution)
    assert isinstance(error, InverseError)
    assert error.solution is solution
    with pytest.raises(SolverError, match='osqp failed: max_iter'):
        raise error
