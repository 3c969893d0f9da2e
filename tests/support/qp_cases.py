"""Hand-solved, random and recorded-sequence box QPs and BVLS (scipy), shared by the QP tests."""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.linalg import solve_triangular
from scipy.optimize import lsq_linear

from jaw_inverse.qp.problem import BoxQP, Solution
from jaw_inverse.qp.registry import make_solver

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
