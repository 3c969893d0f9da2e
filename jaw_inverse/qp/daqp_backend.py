"""The daqp backend of the box QP: an exact dual active-set method (the default solver)."""
from __future__ import annotations

import time
from typing import Any, ClassVar

import daqp
import numpy as np
from numpy.typing import NDArray

from jaw_inverse.errors import SettingError
from jaw_inverse.qp.problem import (
    Array,
    BoxQP,
    BoxQPSolver,
    Solution,
    active_bounds,
    check_settings,
)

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
        check_settings(self.name, settings, set(self._model.settings))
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
        lower, upper = active_bounds(warm_start, problem, self.active_tol)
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
