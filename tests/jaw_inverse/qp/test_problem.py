"""jaw_inverse.qp.problem.BoxQP: input checks naming the field, KKT residuals, size and warm-start checks."""
from __future__ import annotations

import numpy as np
import pytest

from jaw_inverse.errors import (
    ProblemError,
)
from jaw_inverse.qp.problem import BoxQP, KKTResiduals, Solution
from jaw_inverse.qp.registry import SOLVERS, make_solver
from tests.support.qp_cases import (
    SOLVED,
)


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
