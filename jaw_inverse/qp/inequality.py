r"""A box QP with general linear inequality rows, and its daqp solver.

.. math::

    \min_x \; \tfrac{1}{2} x^T P x + q^T x
    \quad \text{subject to} \quad lb \le x \le ub, \quad C x \ge c_{lb}

The one-sided constraints of :mod:`jaw_inverse.extended` are such rows. Of the backends only daqp
solves general inequalities (its constraint matrix); ``active_set`` (the compiled box solver) and
the osqp backends are box-only here and are refused by name (:mod:`jaw_inverse.extended`).
Multipliers follow :mod:`jaw_inverse.qp.problem`: ``P x + q + z + C^T y = 0`` with ``z`` on the
bounds and ``y <= 0`` on the rows (``y_r < 0``: row ``r`` is binding and pushes the optimum).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import daqp
import numpy as np

from jaw_inverse.errors import ProblemError
from jaw_inverse.qp.problem import Array, BoxQP, Solution

#: daqp's "no bound" value.
DAQP_INF = 1e30
_DAQP_STATUS = {1: 'optimal', 2: 'optimal_inaccurate', 4: 'optimal_inaccurate', -1: 'infeasible', -3: 'unbounded',
                -4: 'max_iter', -5: 'non_convex', -7: 'time_limit'}


@dataclass
class InequalityQP(BoxQP):
    """A :class:`~jaw_inverse.qp.problem.BoxQP` with rows ``C x >= c_lb``.

    Parameters
    ----------
    C : ndarray, shape (m, n)
        Inequality rows (finite).
    c_lb : ndarray, shape (m,)
        Their lower bounds (finite).
    """

    C: Array
    c_lb: Array

    def __post_init__(self) -> None:
        super().__post_init__()
        self.C = np.asarray(self.C, dtype=np.float64)
        self.c_lb = np.asarray(self.c_lb, dtype=np.float64)

    def check(self) -> None:
        """:meth:`BoxQP.check`, then the rows' shapes and finiteness.

        Raises
        ------
        ProblemError
            Naming the offending field.
        """
        super().check()
        m = self.c_lb.shape[0] if self.c_lb.ndim == 1 else -1
        if self.C.shape != (m, self.n):
            raise ProblemError(f'C must have shape (m, n) = ({m}, {self.n}) with m = len(c_lb); got {self.C.shape}')
        for name, arr in (('C', self.C), ('c_lb', self.c_lb)):
            if not np.isfinite(arr).all():
                raise ProblemError(f'{name} must be finite; got {arr[~np.isfinite(arr)][0]}')

    def row_values(self, x: Array) -> Array:
        """``C x - c_lb`` (>= 0 where the rows hold)."""
        return self.C @ x - self.c_lb


class DaqpInequalitySolver:
    """daqp on an :class:`InequalityQP` (dual active set, exact up to rounding).

    Settings as :class:`~jaw_inverse.qp.daqp_backend.DaqpSolver`'s defaults: ``primal_tol`` 1e-12 and
    ``eps_prox`` 0 (a singular P is reported, never regularised silently). A new workspace per solve:
    the rows change with the contact mode.
    """

    name = 'daqp'

    def __init__(self, primal_tol: float = 1e-12) -> None:
        self.primal_tol = primal_tol

    def solve(self, problem: InequalityQP) -> Solution:
        """Solve ``problem``; ``extras['row_multipliers']`` are the rows' ``y``.

        Returns
        -------
        Solution
            Check ``found`` before using ``x``; the status of a failed solve is daqp's
            (``'infeasible'`` when no ``x`` satisfies the bounds and rows).
        """
        start = time.perf_counter()
        problem.check()
        n, m = problem.n, problem.c_lb.shape[0]
        upper = np.concatenate([problem.ub, np.full(m, DAQP_INF)])
        lower = np.concatenate([problem.lb, problem.c_lb])
        x, _, exitflag, info = daqp.solve(problem.P, problem.q, np.ascontiguousarray(problem.C), upper, lower,
                                          np.zeros(n + m, dtype=np.int32), primal_tol=self.primal_tol,
                                          eps_prox=0.0)
        status = _DAQP_STATUS.get(exitflag, 'numerical_error')
        multipliers = np.asarray(info['lam'], dtype=float)
        return Solution(np.asarray(x, dtype=float), status, status == 'optimal', int(info['iterations']),
                        time.perf_counter() - start, multipliers[:n], self.name,
                        {'backend_status': exitflag, 'row_multipliers': multipliers[n:]})
