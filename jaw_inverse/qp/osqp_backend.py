"""The osqp backends of the box QP.

:class:`OsqpSolver` is plain osqp (ADMM), accurate only to its tolerances;
:class:`RefinedOsqpSolver` follows it with an exact primal active-set refinement.
"""
from __future__ import annotations

import math
import time
from typing import Any, ClassVar

import numpy as np
import osqp
import scipy.sparse as sp
from scipy.linalg.lapack import dposv

from jaw_inverse.errors import SettingError
from jaw_inverse.qp.problem import Array, BoxQP, BoxQPSolver, Solution, active_bounds

_OSQP_STATUS = {
    osqp.SolverStatus.OSQP_SOLVED: 'optimal',
    osqp.SolverStatus.OSQP_SOLVED_INACCURATE: 'optimal_inaccurate',
    osqp.SolverStatus.OSQP_PRIMAL_INFEASIBLE: 'infeasible',
    osqp.SolverStatus.OSQP_PRIMAL_INFEASIBLE_INACCURATE: 'infeasible',
    osqp.SolverStatus.OSQP_DUAL_INFEASIBLE: 'unbounded',
    osqp.SolverStatus.OSQP_DUAL_INFEASIBLE_INACCURATE: 'unbounded',
    osqp.SolverStatus.OSQP_MAX_ITER_REACHED: 'max_iter',
    osqp.SolverStatus.OSQP_TIME_LIMIT_REACHED: 'time_limit',
    osqp.SolverStatus.OSQP_NON_CVX: 'non_convex',
}


class OsqpSolver(BoxQPSolver):
    """osqp (ADMM) with ``A = I``, set up once; P, q, l, u are updated in place every step.

    Parameters
    ----------
    n : int
        Problem size.
    validate : bool
        See :class:`BoxQPSolver`.
    active_tol : float
        Where a warm start is within ``active_tol * (ub - lb)`` of a bound, its dual
        estimate is ``-(P x + q)``; elsewhere 0.
    **settings
        osqp settings, for example:

        ============== ======== ======================================================
        name           default  meaning
        ============== ======== ======================================================
        eps_abs        1e-8     absolute tolerance (osqp: 1e-3)
        eps_rel        1e-8     relative tolerance (osqp: 1e-3)
        max_iter       4000     ADMM iterations
        polishing      True     active-set polish of the ADMM solution (osqp: False)
        verbose        False
        ============== ======== ======================================================

    Notes
    -----
    'optimal' means osqp's own criteria: residuals within ``eps_abs + eps_rel`` times the
    size of ``P x``, ``q`` and ``z``. With ``cond(P) ~ 1e7`` that leaves ``x`` off by up
    to ~0.3 on [0, 1] (bench/bench_qp.py); use ``osqp_refined`` or ``daqp`` for exact
    answers.

    osqp's Ruiz scaling is computed once, at construction, from the placeholder
    ``P = I`` (so it is the identity) and kept when the data are updated. The hot path
    calls osqp's compiled solver object directly: the Python wrapper's ``update`` and
    ``solve`` add about 50 us per step (osqp 1.1.3, measured). osqp 1.1.3 prints
    "Polishing not needed" even with ``verbose=False`` when no bound is active.
    """

    name = 'osqp'
    DEFAULTS: ClassVar[dict[str, Any]] = {'eps_abs': 1e-8, 'eps_rel': 1e-8, 'polishing': True,
                                          'warm_starting': True, 'verbose': False}

    def __init__(self, n: int, validate: bool = True, active_tol: float = 1e-9,
                 **settings: Any) -> None:
        super().__init__(n, validate)
        self.active_tol = active_tol
        rows, cols = np.triu_indices(self.n)
        order = np.lexsort((rows, cols))  # CSC order: column by column
        rows, cols = rows[order], cols[order]
        self._p_flat = rows * self.n + cols
        self._p_data = np.empty(rows.size)
        indptr = np.concatenate(([0], np.cumsum(np.arange(1, self.n + 1))))
        p_upper = sp.csc_matrix((np.eye(self.n)[rows, cols], rows, indptr),
                                shape=(self.n, self.n))
        self._osqp = osqp.OSQP()
        try:
            self._osqp.setup(p_upper, np.zeros(self.n), sp.identity(self.n, format='csc'),
                             -np.ones(self.n), np.ones(self.n), **{**self.DEFAULTS, **settings})
        except (TypeError, ValueError) as err:
            raise SettingError(f'osqp rejected the settings {settings}: {err}') from err
        self._backend = self._osqp._solver  # compiled OSQPSolver: the per-step hot path
        self._zeros = np.zeros(self.n)

    def _warm_start(self, problem: BoxQP, warm_start: Array | None,
                    hot: Solution | None) -> None:
        """Start ADMM from the last solution (hot), ``warm_start`` with estimated duals, or 0."""
        if hot is not None:
            self._backend.warm_start(hot.x, hot.z)
            return
        if warm_start is None:
            self._backend.warm_start(self._zeros, self._zeros)
            return
        guess = np.asarray(warm_start, dtype=np.float64)
        lower, upper = active_bounds(guess, problem, self.active_tol)
        y = np.where(lower | upper, -(problem.P @ guess + problem.q), 0.0)
        self._backend.warm_start(guess, y)

    def _run(self, problem: BoxQP, warm_start: Array | None,
             hot: Solution | None) -> tuple[Array, Array, str, int, str]:
        """Update the data and run osqp; return ``x, z, status, iterations, backend_status``.

        If osqp rejects the new data (an indefinite P makes its KKT matrix not
        quasi-definite), it still holds the previous problem, so nothing is solved and
        ``x`` and ``z`` are NaN.
        """
        np.take(problem.P, self._p_flat, out=self._p_data)
        code = self._backend.update_data_mat(P_x=self._p_data, P_i=None, A_x=None, A_i=None)
        if code != 0:
            return self._nans(), self._nans(), 'non_convex', 0, f'update_data_mat error {code}'
        code = self._backend.update_data_vec(q=problem.q, l=problem.lb, u=problem.ub)
        if code != 0:
            return (self._nans(), self._nans(), 'numerical_error', 0,
                    f'update_data_vec error {code}')
        self._warm_start(problem, warm_start, hot)
        self._backend.solve()
        info, solution = self._backend.info, self._backend.solution
        return (solution.x, solution.y, _OSQP_STATUS.get(info.status_val, 'numerical_error'),
                info.iter, info.status)

    def solve(self, problem: BoxQP, warm_start: Array | None = None) -> Solution:
        """Solve with osqp; see :meth:`BoxQPSolver.solve`."""
        start = time.perf_counter()
        x, z, status, iterations, backend = self._run(problem, warm_start,
                                                      self._start(problem, warm_start))
        return self._finish(Solution(x, status, status == 'optimal', iterations,
                                     time.perf_counter() - start, z, self.name,
                                     {'backend_status': backend}))


class RefinedOsqpSolver(OsqpSolver):
    """osqp, then an exact primal active-set refinement on the box.

    The bounds at which osqp's ``x`` lies (within ``active_tol``) start a primal
    active-set method: each iteration solves the reduced KKT system ``P_FF d_F = -g_F``
    on the free set F by Cholesky (LAPACK) and either steps to the first bound in the
    way, or releases the bound whose multiplier has the wrong sign, until the KKT
    conditions hold to rounding. If they do not within ``max_refine_iter`` iterations,
    or a reduced matrix is not positive definite, the status is ``'refinement_failed'``.

    The refinement does not need osqp to converge: an osqp ``max_iter`` iterate is refined
    as well (``extras['backend_status']`` keeps osqp's status), which is why osqp runs
    with loose tolerances here.

    Parameters
    ----------
    n : int
        Problem size.
    validate : bool
        See :class:`BoxQPSolver`.
    active_tol : float
        osqp's ``x`` within ``active_tol * (ub - lb)`` of a bound starts on that bound.
    max_refine_iter : int
        Active-set iterations before giving up.
    dual_tol : float
        A multiplier counts as wrongly signed beyond ``dual_tol`` times a bound on the
        rounding scale of the gradient, ``|q|_2 + |P|_F (|lb|_2^2 + |ub|_2^2)^(1/2)``.
        That bound is loose: on the controller's REST->OPEN problems (cond(P) ~ 7e9 in the
        paper's units) ``dual_tol = 1e-13`` stopped on a wrong active set with x off by up
        to 9e-4, 1e-15 by 1e-5, and the default 1e-17 agrees with BVLS to 4e-9.
    **settings
        osqp settings (see :class:`OsqpSolver`); the defaults here are
        ``eps_abs = eps_rel = 1e-3``, ``polishing = False`` and ``max_iter = 200`` (a
        bounded osqp time; the refinement finishes the job).
    """

    name = 'osqp_refined'
    DEFAULTS: ClassVar[dict[str, Any]] = {**OsqpSolver.DEFAULTS, 'eps_abs': 1e-3,
                                          'eps_rel': 1e-3, 'polishing': False, 'max_iter': 200}

    def __init__(self, n: int, validate: bool = True, active_tol: float = 1e-6,
                 max_refine_iter: int = 50, dual_tol: float = 1e-17, **settings: Any) -> None:
        super().__init__(n, validate, active_tol, **settings)
        if max_refine_iter < 1:
            raise SettingError(f'max_refine_iter must be >= 1; got {max_refine_iter}')
        self.max_refine_iter = max_refine_iter
        self.dual_tol = dual_tol

    def solve(self, problem: BoxQP, warm_start: Array | None = None) -> Solution:
        """Solve with osqp and refine; see :meth:`BoxQPSolver.solve`."""
        start = time.perf_counter()
        x, z, status, iterations, backend = self._run(problem, warm_start,
                                                      self._start(problem, warm_start))
        extras = {'backend_status': backend, 'refine_iterations': 0}
        if status != 'non_convex' and np.isfinite(x).all():
            x, z, status, extras['refine_iterations'] = self._refine(problem, x)
        return self._finish(Solution(x, status, status == 'optimal', iterations,
                                     time.perf_counter() - start, z, self.name, extras))

    def _refine(self, problem: BoxQP, x_start: Array) -> tuple[Array, Array, str, int]:
        """Run the primal active-set method from ``x_start``; return ``x, z, status, iters``.

        ``side`` is the working set: -1 at the lower bound, +1 at the upper, 0 free.
        """
        P, q, lb, ub = problem.P, problem.q, problem.lb, problem.ub
        slack = self.active_tol * (ub - lb)
        lower, upper = x_start - lb <= slack, ub - x_start <= slack  # also if out of bounds
        side = np.where(lower, -1.0, upper.astype(np.float64))
        x = np.where(lower, lb, np.where(upper, ub, x_start))
        releasable = lb < ub
        # Rounding in P x + q is about eps (|P| |x| + |q|), below eps times this bound on the
        # box; a multiplier within dual_tol times it counts as zero.
        dot = np.dot  # less overhead than @ on small arrays
        scale = math.sqrt(dot(q, q)) + math.sqrt(np.vdot(P, P) * (dot(lb, lb) + dot(ub, ub)))
        tol = self.dual_tol * scale
        for iteration in range(1, self.max_refine_iter + 1):
            grad = dot(P, x) + q
            (free,) = (side == 0.0).nonzero()
            if free.size:
                step = _newton_step(P[free[:, None], free], grad[free])
                if step is None:
                    break
                alpha, block = _ratio_test(x[free], step, lb[free], ub[free])
                x[free] += alpha * step
                if block >= 0:  # a bound is in the way: add it, stay on the new face
                    j = free[block]
                    side[j] = -1.0 if step[block] < 0 else 1.0
                    x[j] = lb[j] if side[j] < 0 else ub[j]
                    continue
                grad = dot(P, x) + q
            wrong = side * releasable * grad  # > 0: the multiplier -grad has the wrong sign
            j = int(wrong.argmax())
            if wrong[j] <= tol:
                return x, -grad * (side != 0.0), 'optimal', iteration
            side[j] = 0.0
        return x, -(dot(P, x) + q) * (side != 0.0), 'refinement_failed', iteration


def _newton_step(p_free: Array, grad_free: Array) -> Array | None:
    """Solve ``p_free d = -grad_free`` by Cholesky; None if ``p_free`` is not definite."""
    _, step, info = dposv(p_free.T, grad_free, lower=0)  # .T: Fortran order, same matrix
    return None if info != 0 else -step


def _ratio_test(x: Array, step: Array, lb: Array, ub: Array) -> tuple[float, int]:
    """Return the largest feasible step length in [0, 1] and the blocking index (-1: none)."""
    target = x + step
    if np.maximum(lb - target, target - ub).max() <= 0.0:
        return 1.0, -1
    (out,) = ((target < lb) | (target > ub)).nonzero()
    d = step[out]  # nonzero: x is feasible and x + d is not
    room = (np.where(d < 0, lb[out], ub[out]) - x[out]) / d
    k = int(room.argmin())
    return max(float(room[k]), 0.0), int(out[k])
