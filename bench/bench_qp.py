"""Benchmark the box-QP backends on a slowly varying sequence shaped like the controller's QP.

Run ``python bench/bench_qp.py``. Each problem is ``P = H^T H + 0.1 diag(1/w)``,
``q = -H^T b`` with ``H`` (7 x 13) whose column norms span 1e-3..1e3, bounds [0, 1], and
``H``, ``b`` varying smoothly over 2000 steps of 1 ms. Every backend is run warm-started
(from the previous step's ``x``, i.e. a hot start) and cold; the error is against
``scipy.optimize.lsq_linear(method='bvls')`` on the Cholesky-factored problem.

:func:`benchmark_solvers` takes any list of :class:`BoxQP` (e.g. recorded controller
problems) and :func:`print_table` prints its rows.
"""
from __future__ import annotations

import sys
import time
import timeit
from collections import Counter
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
from scipy.linalg import solve_triangular
from scipy.optimize import lsq_linear

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from jaw_inverse.qp.problem import BoxQP, BoxQPSolver, Solution
from jaw_inverse.qp.registry import SOLVERS, make_solver

_WARMUP = 200


def _scaled_columns(matrix: np.ndarray, norms: np.ndarray) -> np.ndarray:
    """Return ``matrix`` with its columns rescaled to the given Euclidean norms."""
    return matrix * (norms / np.linalg.norm(matrix, axis=0))


def slowly_varying_problems(steps: int = 2000, n: int = 13, rows: int = 7, dt: float = 1e-3,
                            seed: int = 0) -> list[BoxQP]:
    """Return ``steps`` box QPs whose data drift smoothly, like a 1 kHz control loop.

    The unconstrained optimum wanders through and beyond the box [0, 1]^n, so the active
    set changes along the sequence.
    """
    rng = np.random.default_rng(seed)
    scales = rng.permutation(np.logspace(-3, 3, n))
    h0 = _scaled_columns(rng.standard_normal((rows, n)), scales)
    dh = _scaled_columns(rng.standard_normal((rows, n)), scales)
    reg = 0.1 * np.diag(1.0 / rng.uniform(0.5, 2.0, n))
    a0 = rng.uniform(-0.5, 1.5, n)
    phase = rng.uniform(0.0, 2.0 * np.pi, n)
    problems = []
    for k in range(steps):
        t = k * dt
        h = h0 + 0.05 * np.sin(2.0 * np.pi * 0.3 * t) * dh
        b = h @ (a0 + 0.5 * np.sin(2.0 * np.pi * 0.5 * t + phase))
        problems.append(BoxQP(h.T @ h + reg, -h.T @ b, np.zeros(n), np.ones(n)))
    return problems


def reference_solution(problem: BoxQP) -> np.ndarray:
    """Solve ``problem`` as bounded least squares ``|L^T x + L^-1 q|`` (``P = L L^T``) by BVLS."""
    chol = np.linalg.cholesky(problem.P)
    target = -solve_triangular(chol, problem.q, lower=True)
    result = lsq_linear(chol.T, target, bounds=(problem.lb, problem.ub), method='bvls',
                        tol=1e-14, max_iter=1000)
    if result.status < 1:
        raise RuntimeError(f'BVLS reference failed: {result.message}')
    return result.x


def _solve_all(solver: BoxQPSolver, problems: list[BoxQP],
               warm: bool) -> tuple[list[float], list[float], list[Solution]]:
    """Solve ``problems`` in order; return wall-clock and thread-CPU seconds and solutions.

    The CPU time leaves out preemption by other processes.
    """
    wall, cpu, solutions = [], [], []
    previous = None
    for problem in problems:
        start, start_cpu = time.perf_counter(), time.thread_time()
        solution = solver.solve(problem, warm_start=previous if warm else None)
        wall.append(time.perf_counter() - start)
        cpu.append(time.thread_time() - start_cpu)
        solutions.append(solution)
        previous = solution.x
    return wall, cpu, solutions


def _run(name: str, problems: list[BoxQP],
         warm: bool) -> tuple[list[float], list[float], list[Solution]]:
    """Time one solver instance on ``problems``, after a throwaway run to warm the caches."""
    _solve_all(make_solver(name, problems[0].n), problems[:_WARMUP], warm)
    return _solve_all(make_solver(name, problems[0].n), problems, warm)


def benchmark_solvers(problems: list[BoxQP], solvers: Iterable[str] = tuple(SOLVERS),
                      warm_modes: Iterable[bool] = (True, False)) -> list[dict[str, Any]]:
    """Time every solver on ``problems`` (one instance each, solved in order).

    Parameters
    ----------
    problems : list of BoxQP
        A sequence of problems of one size, e.g. recorded from the controller.
    solvers : iterable of str
        Names from :data:`jaw_inverse.qp.registry.SOLVERS`.
    warm_modes : iterable of bool
        True: warm-start each solve from the previous ``x``; False: cold.

    Returns
    -------
    list of dict
        One row per (solver, warm mode): ``solver``, ``warm``, ``median_us`` and ``p99_us``
        (wall clock), ``p99_cpu_us`` (thread CPU time, without preemption), ``max_err``
        (max |x - x_bvls|), ``max_kkt`` (largest KKT residual),
        ``median_iter``, ``not_found`` and ``statuses`` (status counts).
    """
    references = [reference_solution(problem) for problem in problems]
    rows = []
    for name in solvers:
        for warm in warm_modes:
            wall, cpu, solutions = _run(name, problems, warm)
            rows.append({
                'solver': name,
                'warm': warm,
                'median_us': 1e6 * float(np.median(wall)),
                'p99_us': 1e6 * float(np.percentile(wall, 99)),
                'p99_cpu_us': 1e6 * float(np.percentile(cpu, 99)),
                'max_err': max(float(np.max(np.abs(s.x - r))) for s, r in
                               zip(solutions, references)),
                'max_kkt': max(max(s.kkt_residuals(p)) for s, p in zip(solutions, problems)),
                'median_iter': float(np.median([s.iterations for s in solutions])),
                'not_found': sum(not s.found for s in solutions),
                'statuses': dict(Counter(s.status for s in solutions)),
            })
    return rows


def print_table(rows: list[dict[str, Any]]) -> None:
    """Print :func:`benchmark_solvers` rows as a fixed-width table."""
    print(f'{"solver":<13} {"start":<5} {"median us":>9} {"p99 us":>8} {"p99 cpu":>8} '
          f'{"max|x-x*|":>10} {"max KKT":>9} {"iter":>5} {"!found":>6}  statuses')
    for row in rows:
        print(f'{row["solver"]:<13} {"warm" if row["warm"] else "cold":<5} '
              f'{row["median_us"]:9.1f} {row["p99_us"]:8.1f} {row["p99_cpu_us"]:8.1f} '
              f'{row["max_err"]:10.1e} '
              f'{row["max_kkt"]:9.1e} {row["median_iter"]:5.0f} {row["not_found"]:6d}  '
              f'{row["statuses"]}')


def main() -> None:
    """Benchmark every backend on the synthetic sequence and print the table."""
    problems = slowly_varying_problems()
    conds = [np.linalg.cond(p.P) for p in problems[::100]]
    check_us = 1e6 * timeit.timeit(problems[0].check, number=2000) / 2000
    print(f'{len(problems)} problems, n = {problems[0].n}, cond(P) '
          f'{min(conds):.1e}..{max(conds):.1e}; BoxQP.check() {check_us:.1f} us per call '
          f'(included in every time below)')
    print_table(benchmark_solvers(problems))


if __name__ == '__main__':
    main()
