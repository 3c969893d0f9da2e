r"""The box-constrained QP of one control step, as data, and the solvers that run it.

Every control step (1 kHz) poses a small dense strictly convex QP in the activations
(:class:`BoxQP`). A solver is created once for the problem size and reused every step,
warm-started from the previous step's solution:

* :class:`DaqpSolver` -- daqp, an exact dual active-set method (the default choice);
* :class:`OsqpSolver` -- osqp (ADMM), accurate only to its tolerances;
* :class:`RefinedOsqpSolver` -- osqp followed by an exact primal active-set refinement.

Solvers never fall back silently: a failed solve returns a :class:`Solution` with
``found=False`` and the backend's iterate, and the caller decides what to do.

Multiplier convention (all backends): ``z = -(P x + q)`` on the bounds, so that
``P x + q + z = 0``; ``z_i <= 0`` at a lower bound, ``z_i >= 0`` at an upper bound and
``z_i = 0`` for a free variable.
"""
from __future__ import annotations

import math
import time
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, ClassVar, NamedTuple

import daqp
import numpy as np
import osqp
import scipy.sparse as sp
from numpy.typing import NDArray
from scipy.linalg.lapack import dposv

from jaw_inverse.errors import ProblemError, SettingError, SolverNotFound
from jaw_inverse.kernels import box_qp_valid

Array = NDArray[np.float64]

SYMMETRY_RTOL = 1e-12
"""Largest allowed ``|P - P^T|`` relative to ``max |P|``."""

STATUSES = ('optimal', 'optimal_inaccurate', 'max_iter', 'time_limit', 'infeasible',
            'unbounded', 'non_convex', 'numerical_error', 'refinement_failed')
"""Every :attr:`Solution.status`; only ``'optimal'`` sets ``found``."""

_P_ALLOWED = 'P must be symmetric positive definite (n x n, finite)'


def _first_index(mask: NDArray[np.bool_]) -> list[int]:
    """Return the index of the first True entry of ``mask`` as a list of ints."""
    return [int(i) for i in np.argwhere(mask)[0]]


def _as_float_array(name: str, value: Any) -> Array:
    """Convert ``value`` to a float64 array (no copy if it already is one)."""
    try:
        return np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise ProblemError(f'{name} must be a real array; got {type(value).__name__}') from err


@dataclass
class BoxQP:
    r"""A strictly convex QP with simple bounds only.

    .. math::

        \min_x \; \tfrac{1}{2} x^T P x + q^T x
        \quad \text{subject to} \quad lb \le x \le ub

    Parameters
    ----------
    P : ndarray, shape (n, n)
        Symmetric positive definite cost matrix (dense).
    q : ndarray, shape (n,)
        Linear cost vector.
    lb, ub : ndarray, shape (n,)
        Finite lower and upper bounds, ``lb <= ub`` (equal bounds fix a variable).

    Notes
    -----
    The fields are converted to float64 arrays (without a copy when they already are);
    :meth:`check` validates them. Positive definiteness is not checked here: the solvers
    factor ``P`` anyway and report ``'non_convex'`` when that fails.
    """

    P: Array
    q: Array
    lb: Array
    ub: Array

    def __post_init__(self) -> None:
        """Convert every field to a float64 array."""
        self.P = _as_float_array('P', self.P)
        self.q = _as_float_array('q', self.q)
        self.lb = _as_float_array('lb', self.lb)
        self.ub = _as_float_array('ub', self.ub)

    @property
    def n(self) -> int:
        """Number of variables, ``len(q)``."""
        return int(self.q.shape[0])

    def check(self) -> None:
        """Validate shapes, finiteness, symmetry of ``P`` and ``lb <= ub``.

        One compiled pass accepts valid data; only data it cannot accept are examined again,
        in Python, to name the defect.

        Raises
        ------
        ProblemError
            Naming the first offending field, what is allowed and what was found.
        """
        self._check_shapes()
        if not box_qp_valid(self.P, self.q, self.lb, self.ub, SYMMETRY_RTOL):
            self._raise_defect()

    def _check_shapes(self) -> None:
        """Raise ProblemError unless P is (n, n) and q, lb, ub are (n,), n >= 1."""
        if self.q.ndim != 1 or self.q.shape[0] < 1:
            raise ProblemError(f'q must be a vector of length n >= 1; got shape {self.q.shape}')
        n = self.q.shape[0]
        if self.P.shape != (n, n):
            raise ProblemError(f'{_P_ALLOWED} with n = len(q) = {n}; got shape {self.P.shape}')
        for name, vec in (('lb', self.lb), ('ub', self.ub)):
            if vec.shape != (n,):
                raise ProblemError(f'{name} must have shape (n,) = ({n},); got {vec.shape}')

    def _raise_defect(self) -> None:
        """Raise ProblemError for the first non-finite, asymmetric or crossed entry, if any."""
        for name, arr in (('P', self.P), ('q', self.q), ('lb', self.lb), ('ub', self.ub)):
            finite = np.isfinite(arr)
            if not finite.all():
                allowed = _P_ALLOWED if name == 'P' else f'{name} must be finite'
                bad = _first_index(~finite)
                raise ProblemError(f'{allowed}; got {arr[tuple(bad)]} at {bad}')
        asym = np.abs(self.P - self.P.T)
        if asym.max() > SYMMETRY_RTOL * np.abs(self.P).max():
            i, j = _first_index(asym == asym.max())
            raise ProblemError(f'{_P_ALLOWED}; got P[{i}, {j}] - P[{j}, {i}] = '
                               f'{self.P[i, j] - self.P[j, i]:.3g} (relative tolerance '
                               f'{SYMMETRY_RTOL:g})')
        crossed = self.lb > self.ub
        if crossed.any():
            (i,) = _first_index(crossed)
            raise ProblemError(f'lb must be <= ub elementwise; got lb[{i}] = {self.lb[i]:g} > '
                               f'ub[{i}] = {self.ub[i]:g}')


class KKTResiduals(NamedTuple):
    """Infinity norms of the KKT residuals of a box-QP solution.

    Attributes
    ----------
    primal : float
        Bound violation, ``max(lb - x, x - ub, 0)``.
    dual : float
        Projected gradient ``x - clip(x - (P x + q), lb, ub)``: the stationarity residual
        with ``z`` recomputed from the gradient (independent of the reported ``z``).
    complementarity : float
        ``max(-z, 0) (x - lb)`` and ``max(z, 0) (ub - x)`` with the reported ``z``.
    """

    primal: float
    dual: float
    complementarity: float


@dataclass
class Solution:
    """What a solver returned for one :class:`BoxQP`.

    Attributes
    ----------
    x : ndarray, shape (n,)
        The solver's final iterate; the optimum only if ``found`` (never replaced by zeros).
    status : str
        One of :data:`STATUSES`.
    found : bool
        True iff ``status == 'optimal'``.
    iterations : int
        Backend iterations (active-set changes for daqp, ADMM iterations for osqp; see
        ``extras['refine_iterations']`` for the refinement of ``osqp_refined``).
    solve_time_s : float
        Wall-clock time of the whole ``solve`` call, s (validation and data transfer included).
    z : ndarray, shape (n,)
        Bound multipliers, ``z = -(P x + q)``: ``<= 0`` at a lower bound, ``>= 0`` at an
        upper bound, 0 where free.
    solver : str
        Name of the solver (a key of :data:`SOLVERS`).
    extras : dict
        Backend details: ``backend_status`` (daqp exitflag or osqp status string) and, for
        ``osqp_refined``, ``refine_iterations``.
    """

    x: Array
    status: str
    found: bool
    iterations: int
    solve_time_s: float
    z: Array
    solver: str
    extras: dict[str, Any] = field(default_factory=dict)

    def kkt_residuals(self, problem: BoxQP) -> KKTResiduals:
        """Return the KKT residuals of this solution for ``problem`` (infinity norms)."""
        x, z, lb, ub = self.x, self.z, problem.lb, problem.ub
        grad = problem.P @ x + problem.q
        primal = max(0.0, float(np.max(lb - x)), float(np.max(x - ub)))
        dual = float(np.max(np.abs(x - np.clip(x - grad, lb, ub))))
        comp = max(float(np.max(np.maximum(-z, 0.0) * np.abs(x - lb))),
                   float(np.max(np.maximum(z, 0.0) * np.abs(ub - x))))
        return KKTResiduals(primal, dual, comp)

    def is_optimal(self, problem: BoxQP, tol: float = 1e-9) -> bool:
        """Return True if ``found`` and every KKT residual is at most ``tol`` (absolute)."""
        return self.found and max(self.kkt_residuals(problem)) <= tol


class BoxQPSolver(ABC):
    """A solver for box QPs of one size ``n``, created once and reused every step.

    Parameters
    ----------
    n : int
        Number of variables of every problem this solver will be given.
    validate : bool
        Run :meth:`BoxQP.check` and check ``warm_start`` before every solve (the size of
        ``q`` is checked in any case).
    """

    name: ClassVar[str]

    def __init__(self, n: int, validate: bool = True) -> None:
        if not isinstance(n, (int, np.integer)) or n < 1:
            raise SettingError(f'n must be a positive int; got {n!r}')
        self.n = int(n)
        self.validate = validate
        self._last: Solution | None = None  # the last solution found

    @abstractmethod
    def solve(self, problem: BoxQP, warm_start: Array | None = None) -> Solution:
        """Solve ``problem``.

        Parameters
        ----------
        problem : BoxQP
            The problem, of size ``self.n``.
        warm_start : ndarray, shape (n,), optional
            A primal guess, typically the previous step's ``Solution.x``: the bounds active
            there (within ``active_tol``) start the solve. If it is the very array this
            solver returned last, and that solve was successful (a hot start), the backend
            state it ended in is reused instead (daqp's working set; osqp's iterates are set
            to that solution's ``x`` and ``z``), which is cheaper. ``None`` starts cold.

        Returns
        -------
        Solution
            Check ``found`` (or ``status``) before using ``x``.
        """

    def _start(self, problem: BoxQP, warm_start: Array | None) -> Solution | None:
        """Validate the input; return the last solution for a hot start, or None."""
        hot = self._last if self._last is not None and warm_start is self._last.x else None
        if self.validate:
            problem.check()
            if warm_start is not None and hot is None:
                guess = np.asarray(warm_start)
                if guess.shape != (self.n,) or not np.isfinite(guess).all():
                    raise ProblemError(f'warm_start must be a finite vector of shape '
                                       f'({self.n},) or None; got shape {guess.shape}')
        if problem.q.shape != (self.n,):  # always: the backends do not check sizes
            raise ProblemError(f'q must have length n = {self.n} (this solver\'s size); '
                               f'got shape {problem.q.shape}')
        return hot

    def _nans(self) -> Array:
        """Return a new NaN vector: the x (and z) of a solve that produced no iterate."""
        return np.full(self.n, np.nan)

    def _finish(self, solution: Solution) -> Solution:
        """Remember ``solution`` if found (for a hot start next time) and return it."""
        self._last = solution if solution.found else None
        return solution


def _check_settings(solver: str, given: dict[str, Any], known: set[str]) -> None:
    """Raise SettingError naming any key of ``given`` that is not in ``known``."""
    unknown = sorted(set(given) - known)
    if unknown:
        raise SettingError(f'unknown {solver} setting(s) {unknown}; allowed: {sorted(known)}')


def _active_bounds(x: Array, problem: BoxQP, tol: float) -> tuple[NDArray[np.bool_],
                                                                     NDArray[np.bool_]]:
    """Return masks of the bounds active at ``x``, within ``tol`` times the bound span."""
    slack = tol * (problem.ub - problem.lb)
    lower = x - problem.lb <= slack
    upper = ~lower & (problem.ub - x <= slack)
    return lower, upper


_DAQP_STATUS = {1: 'optimal', 4: 'optimal_inaccurate', -1: 'infeasible', -3: 'unbounded',
                -4: 'max_iter', -5: 'non_convex', -7: 'time_limit'}
_DAQP_ACTIVE, _DAQP_LOWER = 1, 2  # bits of daqp's per-constraint ``sense`` flags


class DaqpSolver(BoxQPSolver):
    """daqp (dual active set, exact up to rounding), one workspace reused every step.

    The bounds are daqp's simple bounds, with an empty (0 x n) general-constraint matrix.

    Parameters
    ----------
    n : int
        Problem size.
    validate : bool
        See :class:`BoxQPSolver`.
    active_tol : float
        A warm start's bound counts as active within ``active_tol * (ub - lb)``.
    **settings
        daqp settings (``daqp.Model().settings`` lists them; daqp itself ignores unknown
        names, so they are checked here), for example:

        ============== ======== ======================================================
        name           default  meaning
        ============== ======== ======================================================
        primal_tol     1e-12    bound violation accepted at the solution (daqp: 1e-6)
        eps_prox       0        0: a singular P is reported as 'non_convex' (daqp's
                                -1e-6 would regularise it silently)
        iter_limit     10000    active-set iterations
        ============== ======== ======================================================
    """

    name = 'daqp'
    DEFAULTS: ClassVar[dict[str, Any]] = {'primal_tol': 1e-12, 'eps_prox': 0.0}

    def __init__(self, n: int, validate: bool = True, active_tol: float = 1e-9,
                 **settings: Any) -> None:
        super().__init__(n, validate)
        self.active_tol = active_tol
        self._model = daqp.Model()
        _check_settings(self.name, settings, set(self._model.settings))
        try:
            self._model.settings = {**self.DEFAULTS, **settings}
        except (TypeError, ValueError) as err:
            raise SettingError(f'daqp rejected the settings {settings}: {err}') from err
        self._cold_sense = np.zeros(self.n, dtype=np.int32)
        flag, _ = self._model.setup(np.eye(self.n), np.zeros(self.n), np.zeros((0, self.n)),
                                    np.ones(self.n), -np.ones(self.n))
        if flag < 0:
            raise SettingError(f'daqp setup failed with exitflag {flag}; settings {settings}')

    def _sense(self, problem: BoxQP, warm_start: Array | None) -> NDArray[np.int32]:
        """Return daqp's working-set flags: empty (cold) or the bounds active at the guess."""
        if warm_start is None:
            return self._cold_sense
        lower, upper = _active_bounds(warm_start, problem, self.active_tol)
        sense = np.where(upper, _DAQP_ACTIVE, 0).astype(np.int32)
        sense[lower] = _DAQP_ACTIVE | _DAQP_LOWER
        return sense

    def solve(self, problem: BoxQP, warm_start: Array | None = None) -> Solution:
        """Solve with daqp; see :meth:`BoxQPSolver.solve`."""
        start = time.perf_counter()
        if self._start(problem, warm_start) is not None:  # hot: keep daqp's working set
            flag = self._model.update(H=problem.P, f=problem.q, bupper=problem.ub,
                                      blower=problem.lb)
        else:
            flag = self._model.update(H=problem.P, f=problem.q, bupper=problem.ub,
                                      blower=problem.lb, sense=self._sense(problem, warm_start))
        if flag < 0:  # factorising P failed: there is no iterate to return
            return self._finish(Solution(self._nans(), _DAQP_STATUS.get(flag, 'numerical_error'),
                                         False, 0, time.perf_counter() - start, self._nans(),
                                         self.name, {'backend_status': flag}))
        x, _, exitflag, info = self._model.solve()
        status = _DAQP_STATUS.get(exitflag, 'numerical_error')
        return self._finish(Solution(x, status, status == 'optimal', info['iterations'],
                                     time.perf_counter() - start, info['lam'], self.name,
                                     {'backend_status': exitflag}))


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
        lower, upper = _active_bounds(guess, problem, self.active_tol)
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


SOLVERS: dict[str, type[BoxQPSolver]] = {
    DaqpSolver.name: DaqpSolver,
    OsqpSolver.name: OsqpSolver,
    RefinedOsqpSolver.name: RefinedOsqpSolver,
}
"""Every solver, by name."""


def make_solver(name: str, n: int, **settings: Any) -> BoxQPSolver:
    """Create the solver ``name`` for problems of size ``n``.

    Parameters
    ----------
    name : str
        A key of :data:`SOLVERS`: ``'daqp'``, ``'osqp'`` or ``'osqp_refined'``.
    n : int
        Number of variables.
    **settings
        Keyword arguments of that solver class (its own and its backend's settings).

    Returns
    -------
    BoxQPSolver
        A solver to reuse for every step.

    Raises
    ------
    SolverNotFound
        If ``name`` is unknown; the message lists the available names.
    SettingError
        If a setting is unknown or rejected; the message names it.
    """
    try:
        cls = SOLVERS[name]
    except KeyError as err:
        raise SolverNotFound(f'no QP solver named {name!r}; available: '
                             f'{", ".join(SOLVERS)}') from err
    return cls(n, **settings)
