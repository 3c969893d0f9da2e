"""The inequality QP and its daqp solver against an independent solver (quadprog through qpsolvers)."""
from __future__ import annotations

import numpy as np
import pytest
import qpsolvers

from jaw_inverse.errors import ProblemError
from jaw_inverse.qp.inequality import DaqpInequalitySolver, InequalityQP


def random_problem(rng: np.random.Generator, n: int = 13, m: int = 3, cond: float = 1e6) -> InequalityQP:
    """A strictly convex QP of the controller's size, ill-conditioned, with rows that bind at the optimum."""
    Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    P = Q @ np.diag(np.geomspace(1.0, cond, n)) @ Q.T
    P = 0.5 * (P + P.T)
    q = -P @ rng.uniform(-0.5, 1.5, n)  # unconstrained optimum partly outside the box
    C = rng.normal(size=(m, n))
    c_lb = C @ rng.uniform(0.2, 0.8, n) + 0.3  # rows that cut off part of the box
    return InequalityQP(P, q, np.zeros(n), np.ones(n), C, c_lb)


def quadprog(problem: InequalityQP) -> np.ndarray:
    x = qpsolvers.solve_qp(problem.P, problem.q, G=-problem.C, h=-problem.c_lb, lb=problem.lb, ub=problem.ub,
                           solver='quadprog')
    assert x is not None
    return x


@pytest.mark.parametrize('seed', range(10))
def test_daqp_agrees_with_quadprog(seed):
    problem = random_problem(np.random.default_rng(seed))
    solution = DaqpInequalitySolver().solve(problem)
    assert solution.found
    reference = quadprog(problem)
    assert np.abs(solution.x - reference).max() < 1e-6
    assert problem.row_values(solution.x).min() > -1e-9
    binding = problem.row_values(solution.x) < 1e-9
    y = solution.extras['row_multipliers']
    assert np.all(y <= 1e-9) and np.all(np.abs(y[~binding]) < 1e-9)  # y <= 0, zero off the binding rows
    stationarity = problem.P @ solution.x + problem.q + solution.z + problem.C.T @ y
    assert np.abs(stationarity).max() < 1e-6 * np.abs(problem.q).max()


def test_conflicting_rows_are_reported_infeasible():
    n = 4
    C = np.array([[1.0, 0, 0, 0], [-1.0, 0, 0, 0]])
    c_lb = np.array([0.7, -0.3])  # x0 >= 0.7 and x0 <= 0.3
    problem = InequalityQP(np.eye(n), np.zeros(n), np.zeros(n), np.ones(n), C, c_lb)
    solution = DaqpInequalitySolver().solve(problem)
    assert not solution.found and solution.status == 'infeasible'


@pytest.mark.parametrize('field, C, c_lb', [('C', np.ones((2, 3)), np.zeros(2)), ('c_lb', np.ones((1, 4)), [np.nan])])
def test_malformed_rows_are_refused_by_name(field, C, c_lb):
    problem = InequalityQP(np.eye(4), np.zeros(4), np.zeros(4), np.ones(4), C, np.asarray(c_lb, dtype=float))
    with pytest.raises(ProblemError, match=f'^{field} must'):
        problem.check()
