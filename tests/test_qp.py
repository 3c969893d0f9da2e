"""Tests of jaw_inverse.qp.problem and its solvers (qp_daqp, qp_osqp, solvers).

Hand-solved box QPs, ill-conditioned random QPs against BVLS, warm-started sequences, input validation
and honest failure statuses.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pytest
from scipy.linalg import solve_triangular
from scipy.optimize import lsq_linear

from jaw_inverse.errors import (
    InverseError,
    ProblemError,
    SettingError,
    SolverError,
    SolverNotFound,
)
from jaw_inverse.qp.active_set import ActiveSetSolver
from jaw_inverse.qp.daqp_backend import DaqpSolver
from jaw_inverse.qp.osqp_backend import OsqpSolver, RefinedOsqpSolver
from jaw_inverse.qp.problem import STATUSES, BoxQP, KKTResiduals, Solution
from jaw_inverse.qp.registry import SOLVERS, make_solver

EXACT = ('daqp', 'osqp_refined', 'active_set')
N = 13


class Solved(NamedTuple):
    """A box QP with its exact solution and multipliers (z = -(P x + q))."""

    problem: BoxQP
    x: np.ndarray
    z: np.ndarray


def _solved_problems() -> dict[str, Solved]:
    """Return small QPs solved by hand (the derivation is in each comment)."""
    cases = {}
    # Separable; the unconstrained optimum (1, 2) exceeds ub_2 = 1, so x_2 = 1 and
    # z_2 = -(4 * 1 - 8) = 4 >= 0 (upper bound); x_1 = 1 is free.
    cases['upper'] = Solved(BoxQP(np.diag([2.0, 4.0]), [-2.0, -8.0], [0.0, 0.0], [1.5, 1.0]),
                            np.array([1.0, 1.0]), np.array([0.0, 4.0]))
    # Coupled; the unconstrained optimum (-7/3, 8/3) has x_1 < 0. With x_1 = 0, x_2
    # minimises x_2^2 - 3 x_2, so x_2 = 3/2 and z_1 = -(1 * 3/2 + 2) = -7/2 <= 0.
    cases['lower'] = Solved(BoxQP([[2.0, 1.0], [1.0, 2.0]], [2.0, -3.0], [0.0, 0.0],
                                  [10.0, 10.0]),
                            np.array([0.0, 1.5]), np.array([-3.5, 0.0]))
    # Built from the KKT conditions: x* = (0, 1/2, 1) on [0, 1]^3 with z* = (-1, 0, 2),
    # so q = -z* - P x* = (1, 0, -2) - (1/2, 5/2, 5/2); P is PD and complementarity is
    # strict, so x* is the unique optimum.
    p3 = np.array([[4.0, 1.0, 0.0], [1.0, 3.0, 1.0], [0.0, 1.0, 2.0]])
    cases['mixed'] = Solved(BoxQP(p3, [0.5, -2.5, -4.5], np.zeros(3), np.ones(3)),
                            np.array([0.0, 0.5, 1.0]), np.array([-1.0, 0.0, 2.0]))
    # Interior: x = -P^-1 q = [[1, -1/2], [-1/2, 2]] (1, 1/2) / (7/4) = (3/7, 2/7).
    cases['interior'] = Solved(BoxQP([[2.0, 0.5], [0.5, 1.0]], [-1.0, -0.5], [-1.0, -1.0],
                                     [1.0, 1.0]),
                               np.array([3.0, 2.0]) / 7.0, np.zeros(2))
    # Degenerate: the optimum x = 0 of |x|^2 / 2 sits on the lower bounds with z = 0.
    cases['degenerate'] = Solved(BoxQP(np.eye(2), np.zeros(2), np.zeros(2), np.ones(2)),
                                 np.zeros(2), np.zeros(2))
    # A fixed variable (lb = ub = 1/2): z_1 = -(1/2 - 1) = 1/2; x_2 = 1 is free.
    cases['fixed'] = Solved(BoxQP(np.eye(2), [-1.0, -1.0], [0.5, 0.0], [0.5, 2.0]),
                            np.array([0.5, 1.0]), np.array([0.5, 0.0]))
    # Negative bounds: the unconstrained optimum (-3, 3) clips to (-2, 2);
    # z = -(x + q) = (-1, 1): lower bound on x_1, upper bound on x_2.
    cases['negative_box'] = Solved(BoxQP(np.eye(2), [3.0, -3.0], [-2.0, -2.0], [-1.0, 2.0]),
                                   np.array([-2.0, 2.0]), np.array([-1.0, 1.0]))
    return cases


SOLVED = _solved_problems()


def _scaled_columns(matrix: np.ndarray, norms: np.ndarray) -> np.ndarray:
    """Return ``matrix`` with its columns rescaled to the given Euclidean norms."""
    return matrix * (norms / np.linalg.norm(matrix, axis=0))


def _random_problem(rng: np.random.Generator, rows: int) -> BoxQP:
    """Return ``P = H^T H + 0.1 diag(1/w)``, ``q = -H^T b`` with H's column norms in 1e-3..1e3.

    ``b = H a`` with ``a`` drawn in [-0.5, 1.5]^n, so that bounds are active at the optimum.
    """
    h = _scaled_columns(rng.standard_normal((rows, N)), 10.0 ** rng.uniform(-3.0, 3.0, N))
    p = h.T @ h + 0.1 * np.diag(1.0 / rng.uniform(0.5, 2.0, N))
    b = h @ rng.uniform(-0.5, 1.5, N)
    return BoxQP(p, -h.T @ b, np.zeros(N), np.ones(N))


def _sequence(steps: int, seed: int = 7, rows: int = 7) -> list[BoxQP]:
    """Return a slowly varying sequence (1 ms steps) of such problems, like a control loop."""
    rng = np.random.default_rng(seed)
    norms = 10.0 ** rng.uniform(-3.0, 3.0, N)
    h0 = _scaled_columns(rng.standard_normal((rows, N)), norms)
    dh = _scaled_columns(rng.standard_normal((rows, N)), norms)
    reg = 0.1 * np.diag(1.0 / rng.uniform(0.5, 2.0, N))
    a0, phase = rng.uniform(-0.5, 1.5, N), rng.uniform(0.0, 2.0 * np.pi, N)
    problems = []
    for k in range(steps):
        t = 1e-3 * k
        h = h0 + 0.05 * np.sin(2.0 * np.pi * t) * dh
        b = h @ (a0 + 0.5 * np.sin(2.0 * np.pi * 2.0 * t + phase))
        problems.append(BoxQP(h.T @ h + reg, -h.T @ b, np.zeros(N), np.ones(N)))
    return problems


def _bvls(problem: BoxQP) -> np.ndarray:
    """Independent reference: min |L^T x + L^-1 q| on the box (P = L L^T) by BVLS."""
    chol = np.linalg.cholesky(problem.P)
    result = lsq_linear(chol.T, -solve_triangular(chol, problem.q, lower=True),
                        bounds=(problem.lb, problem.ub), method='bvls', tol=1e-14)
    assert result.status > 0, result.message
    return result.x


# --- hand-solved problems ------------------------------------------------------------------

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


def test_kkt_residuals_measure_each_condition() -> None:
    solved = SOLVED['mixed']
    exact = Solution(solved.x, 'optimal', True, 1, 0.0, solved.z, 'hand')
    assert exact.kkt_residuals(solved.problem) == KKTResiduals(0.0, 0.0, 0.0)
    outside = Solution(solved.x - [0.25, 0, 0], 'optimal', True, 1, 0.0, solved.z, 'hand')
    assert outside.kkt_residuals(solved.problem).primal == pytest.approx(0.25)
    # x_2 moved off its optimum: gradient 3 * 0.1 there, so the projected gradient is 0.3.
    moved = Solution(solved.x + [0, 0.1, 0], 'optimal', True, 1, 0.0, solved.z, 'hand')
    assert moved.kkt_residuals(solved.problem).dual == pytest.approx(0.3)
    # A multiplier on x_2, which is 1/2 away from both bounds.
    wrong_z = Solution(solved.x, 'optimal', True, 1, 0.0, solved.z + [0, 2.0, 0], 'hand')
    assert wrong_z.kkt_residuals(solved.problem).complementarity == pytest.approx(1.0)
    assert not wrong_z.is_optimal(solved.problem)
    not_found = Solution(solved.x, 'max_iter', False, 1, 0.0, solved.z, 'hand')
    assert not not_found.is_optimal(solved.problem)


# --- ill-conditioned random problems against BVLS ------------------------------------------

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


def test_plain_osqp_status_is_osqps_own(record_property: pytest.RecordProperty) -> None:
    problem = _random_problem(np.random.default_rng(3), 7)
    solution = make_solver('osqp', N).solve(problem)
    record_property('osqp_err', float(np.max(np.abs(solution.x - _bvls(problem)))))
    expected = {'solved': 'optimal', 'solved inaccurate': 'optimal_inaccurate',
                'maximum iterations reached': 'max_iter'}
    assert solution.status == expected[solution.extras['backend_status']]


# --- warm-started sequences ----------------------------------------------------------------

def _run_sequence(name: str, problems: list[BoxQP], mode: str) -> list[Solution]:
    """Solve in order: 'hot' (previous x itself), 'warm' (a copy of it) or 'cold'."""
    solver = make_solver(name, N)
    solutions: list[Solution] = []
    for problem in problems:
        previous = solutions[-1].x if solutions else None
        guess = {'hot': previous, 'warm': None if previous is None else previous.copy(),
                 'cold': None}[mode]
        solutions.append(solver.solve(problem, warm_start=guess))
    return solutions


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


def test_daqp_warm_start_saves_iterations() -> None:
    problems = _sequence(200)
    iterations = {mode: np.mean([s.iterations for s in _run_sequence('daqp', problems, mode)])
                  for mode in ('hot', 'warm', 'cold')}
    assert iterations['hot'] < 0.5 * iterations['cold']
    assert iterations['warm'] < 0.5 * iterations['cold']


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


# --- bad input -----------------------------------------------------------------------------

def _good() -> BoxQP:
    return BoxQP(np.eye(5) * 2.0, np.ones(5), np.zeros(5), np.ones(5))


def _with(**changes: object) -> BoxQP:
    problem = _good()
    for field, value in changes.items():
        setattr(problem, field, np.asarray(value, dtype=np.float64))
    return problem


def _nan_at(matrix: np.ndarray, index: tuple[int, ...]) -> np.ndarray:
    matrix = matrix.copy()
    matrix[index] = np.nan
    return matrix


BAD_INPUT = [
    (dict(P=_nan_at(np.eye(5), (3, 4))), r'^P must be symmetric positive definite \(n x n, '
                                         r'finite\); got nan at \[3, 4\]$'),
    (dict(P=np.diag([1.0, 1.0, np.inf, 1.0, 1.0])), r'^P must be .*finite.*got inf at \[2, 2\]'),
    (dict(q=[0.0, 0.0, np.nan, 0.0, 0.0]), r'^q must be finite; got nan at \[2\]'),
    (dict(ub=[1.0, 1.0, 1.0, 1.0, np.inf]), r'^ub must be finite; got inf at \[4\]'),
    (dict(P=np.eye(5) + np.triu(np.ones((5, 5)), 1) * 1e-3),
     r'^P must be symmetric.*got P\[0, 1\] - P\[1, 0\] = 0\.001'),
    (dict(lb=[0.0, 2.0, 0.0, 0.0, 0.0]), r'^lb must be <= ub elementwise; got lb\[1\] = 2 > '
                                         r'ub\[1\] = 1$'),
    (dict(P=np.ones((5, 4))), r'^P must be .* with n = len\(q\) = 5; got shape \(5, 4\)'),
    (dict(q=np.ones((5, 1))), r'^q must be a vector of length n >= 1; got shape \(5, 1\)'),
    (dict(lb=np.zeros(4)), r'^lb must have shape \(n,\) = \(5,\); got \(4,\)'),
]


@pytest.mark.parametrize(('changes', 'message'), BAD_INPUT)
def test_check_names_the_field(changes: dict[str, object], message: str) -> None:
    problem = _with(**changes)
    with pytest.raises(ProblemError, match=message):
        problem.check()
    for name in SOLVERS:
        with pytest.raises(ProblemError, match=message):
            make_solver(name, 5).solve(problem)


def test_problem_error_is_a_value_error() -> None:
    with pytest.raises(ValueError, match='lb must be <= ub'):
        _with(lb=np.full(5, 2.0)).check()
    with pytest.raises(ProblemError, match='P must be a real array; got str'):
        BoxQP('not a matrix', np.ones(2), np.zeros(2), np.ones(2))  # type: ignore[arg-type]


def test_tiny_asymmetry_is_accepted() -> None:
    problem = _good()
    problem.P[0, 1] += 1e-13  # relative 5e-14 < 1e-12
    problem.check()
    assert make_solver('daqp', 5).solve(problem).found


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
def test_size_and_warm_start_are_checked(name: str) -> None:
    solver = make_solver(name, 6)
    with pytest.raises(ProblemError, match=r"q must have length n = 6 \(this solver's size\)"):
        solver.solve(_good())
    with pytest.raises(ProblemError, match='q must have length n = 6'):
        make_solver(name, 6, validate=False).solve(_good())
    solver = make_solver(name, 5)
    with pytest.raises(ProblemError, match=r'warm_start must be a finite vector of shape \(5,\)'):
        solver.solve(_good(), warm_start=np.zeros(4))
    with pytest.raises(ProblemError, match='warm_start must be a finite vector'):
        solver.solve(_good(), warm_start=np.full(5, np.nan))


# --- solver registry and settings ----------------------------------------------------------

def test_registry() -> None:
    assert set(SOLVERS) == {'daqp', 'osqp', 'osqp_refined', 'active_set'}
    assert isinstance(make_solver('daqp', 3), DaqpSolver)
    assert isinstance(make_solver('osqp', 3), OsqpSolver)
    assert isinstance(make_solver('osqp_refined', 3), RefinedOsqpSolver)
    assert isinstance(make_solver('active_set', 3), ActiveSetSolver)
    with pytest.raises(SolverNotFound, match=r"^no QP solver named 'qpoases'; available: "
                                             r"daqp, osqp, osqp_refined, active_set$"):
        make_solver('qpoases', 3)
    with pytest.raises(KeyError):
        make_solver('qpoases', 3)


@pytest.mark.parametrize('name', sorted(SOLVERS))
def test_unknown_setting_is_named(name: str) -> None:
    with pytest.raises(SettingError, match='bogus_tol'):
        make_solver(name, 3, bogus_tol=1.0)
    with pytest.raises(SettingError, match='n must be a positive int; got 0'):
        make_solver(name, 0)


def test_backend_settings_are_forwarded() -> None:
    assert make_solver('daqp', 3, iter_limit=7)._model.settings['iter_limit'] == 7
    assert make_solver('osqp', 3, eps_abs=1e-4)._osqp.settings.eps_abs == 1e-4
    with pytest.raises(SettingError, match='osqp rejected the settings'):
        make_solver('osqp', 3, eps_abs='tight')
    with pytest.raises(SettingError, match='max_refine_iter must be >= 1; got 0'):
        make_solver('osqp_refined', 3, max_refine_iter=0)


# --- failures are reported, never papered over ---------------------------------------------

def test_osqp_max_iter_is_reported() -> None:
    solved = SOLVED['mixed']
    solution = make_solver('osqp', 3, max_iter=1).solve(solved.problem)
    assert not solution.found and solution.status == 'max_iter'
    assert solution.extras['backend_status'] == 'maximum iterations reached'
    assert np.isfinite(solution.x).all() and np.any(solution.x != 0.0)  # osqp's iterate
    assert not solution.is_optimal(solved.problem)


def test_daqp_iteration_limit_is_reported() -> None:
    solution = make_solver('daqp', N, iter_limit=1).solve(_random_problem(
        np.random.default_rng(0), 7))
    assert not solution.found and solution.status == 'max_iter'
    assert solution.extras['backend_status'] == -4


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
