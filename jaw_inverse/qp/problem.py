r"""The box-constrained QP of one control step, as data; its solution; the solver interface.

Every control step (1 kHz) poses a small dense strictly convex QP in the activations
(:class:`BoxQP`). A solver (:class:`BoxQPSolver`; the backends are in :mod:`jaw_inverse.qp.daqp_backend`
and :mod:`jaw_inverse.qp.osqp_backend`, created by name with :func:`jaw_inverse.qp.registry.make_solver`) is
created once for the problem size and reused every step, warm-started from the previous step's
solution.

Solvers never fall back silently: a failed solve returns a :class:`Solution` with
``found=False`` and the backend's iterate, and the caller decides what to do.

Multiplier convention (all backends): ``z = -(P x + q)`` on the bounds, so that
``P x + q + z = 0``; ``z_i <= 0`` at a lower bound, ``z_i >= 0`` at an upper bound and
``z_i = 0`` for a free variable.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, ClassVar, NamedTuple

import numpy as np
from numpy.typing import NDArray

from jaw_inverse.errors import ProblemError, SettingError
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


def check_settings(solver: str, given: dict[str, Any], known: set[str]) -> None:
    """Raise SettingError naming any key of ``given`` that is not in ``known``."""
    unknown = sorted(set(given) - known)
    if unknown:
        raise SettingError(f'unknown {solver} setting(s) {unknown}; allowed: {sorted(known)}')


def active_bounds(x: Array, problem: BoxQP, tol: float) -> tuple[NDArray[np.bool_],
                                                                     NDArray[np.bool_]]:
    """Return masks of the bounds active at ``x``, within ``tol`` times the bound span."""
    slack = tol * (problem.ub - problem.lb)
    lower = x - problem.lb <= slack
    upper = ~lower & (problem.ub - x <= slack)
    return lower, upper
