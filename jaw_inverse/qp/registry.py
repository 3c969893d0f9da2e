"""The QP solvers by name: :data:`SOLVERS` and :func:`make_solver`."""
from __future__ import annotations

from typing import Any

from jaw_inverse.errors import SolverNotFound
from jaw_inverse.qp.active_set import ActiveSetSolver
from jaw_inverse.qp.daqp_backend import DaqpSolver
from jaw_inverse.qp.osqp_backend import OsqpSolver, RefinedOsqpSolver
from jaw_inverse.qp.problem import BoxQPSolver

SOLVERS: dict[str, type[BoxQPSolver]] = {
    DaqpSolver.name: DaqpSolver,
    OsqpSolver.name: OsqpSolver,
    RefinedOsqpSolver.name: RefinedOsqpSolver,
    ActiveSetSolver.name: ActiveSetSolver,
}
"""Every solver, by name."""


def make_solver(name: str, n: int, **settings: Any) -> BoxQPSolver:
    """Create the solver ``name`` for problems of size ``n``.

    Parameters
    ----------
    name : str
        A key of :data:`SOLVERS`: ``'daqp'``, ``'osqp'``, ``'osqp_refined'`` or ``'active_set'``.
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
