"""Contact solve of one step with compliant, possibly redundant one-sided constraints.

The step's KKT system (see :mod:`jaw_sim.simulator`) with a compliance ``c`` (1/kg) on every
active row::

    [ M^  -G_A^T ] [ u   ]   [ r   ]
    [ G_A  c I   ] [ lam ] = [ g_A ]

and the complementarity conditions of the one-sided rows: ``lam_i >= 0`` on active rows and
``G_i u - g_i >= 0`` on inactive ones (bilateral rows are always active). With ``c > 0`` the
dual matrix ``G M^-1 G^T + c I`` has a positive-definite symmetric part whenever ``M^`` has, so
it is a P-matrix and the mixed LCP has exactly one solution even when active rows are linearly
dependent (both TMJs, both posterior walls and both bite planes touching at IP: 6+ rows on 6
DOF). Murty's least-index principal pivoting finds it in finitely many steps from any starting
set; warm-started from the last step's set it usually needs one solve. Exact solves are 7-14
unknowns, done with numpy (~15 µs each here), so no compiled kernel is needed. Hand-written
because ``M^`` is not symmetric (geometric muscle stiffness), so the step is an LCP, not a QP
that daqp/osqp could take, and none of the project's libraries solves a mixed LCP.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from jaw_sim.errors import SimulationError

Array = NDArray[np.float64]

#: Complementarity tolerances: impulse (N s) and constraint velocity (m/s).
IMPULSE_TOLERANCE_Ns = 1e-12
VELOCITY_TOLERANCE_M_S = 1e-9
MAX_PIVOTS = 64


def solve_compliant(M_hat: Array, G: Array, rhs: Array, g: Array, active: NDArray[np.bool_],
                    compliance_per_kg: float) -> tuple[Array, Array]:
    """Velocities (6, k) and impulses (nc, k) of the compliant KKT system for the rows in ``active``.

    ``rhs`` is (6, k), ``g`` is (nc, k); inactive rows get zero impulse.
    """
    rows = np.flatnonzero(active)
    na = len(rows)
    kkt = np.zeros((6 + na, 6 + na))
    kkt[:6, :6] = M_hat
    kkt[:6, 6:] = -G[rows].T
    kkt[6:, :6] = G[rows]
    kkt[6:, 6:] = compliance_per_kg * np.eye(na)
    b = np.vstack([rhs, g[rows]])
    try:
        x = np.asarray(np.linalg.solve(kkt, b), dtype=np.float64)
    except np.linalg.LinAlgError as err:
        raise SimulationError(f'compliant KKT system is singular ({err})') from err
    lam = np.zeros((len(active), b.shape[1]))
    lam[rows] = x[6:]
    return x[:6], lam


def solve_contact(M_hat: Array, G: Array, rhs: Array, g: Array, unilateral: NDArray[np.bool_],
                  active: NDArray[np.bool_], compliance_per_kg: float, t_s: float = 0.0
                  ) -> tuple[Array, Array, NDArray[np.bool_]]:
    """Velocity (6,), impulses (nc,) and active set of the step's mixed LCP (Murty's least-index rule).

    Parameters
    ----------
    M_hat : (6, 6) ndarray
        ``M - h D - h^2 K``.
    G : (nc, 6) ndarray
        Constraint rows.
    rhs : (6,) ndarray
        Momentum right-hand side ``M u + h f``.
    g : (nc,) ndarray
        Constraint right-hand sides (m/s).
    unilateral : (nc,) bool ndarray
        One-sided rows.
    active : (nc,) bool ndarray
        Starting guess of the active set (bilateral rows are forced active).
    compliance_per_kg : float
        ``c`` > 0, 1/kg.
    t_s : float
        Time, for the error message.

    Raises
    ------
    SimulationError
        No complementary set within :data:`MAX_PIVOTS` pivots (not expected for a P-matrix).
    """
    active = active | ~unilateral
    for _ in range(MAX_PIVOTS):
        u, lam = solve_compliant(M_hat, G, rhs[:, None], g[:, None], active, compliance_per_kg)
        u, lam = u[:, 0], lam[:, 0]
        gap = G @ u - g
        wrong = unilateral & np.where(active, lam < -IMPULSE_TOLERANCE_Ns, gap < -VELOCITY_TOLERANCE_M_S)
        if not wrong.any():
            return u, lam, active
        first = int(np.argmax(wrong))
        active[first] = not active[first]
    raise SimulationError(f't = {t_s:.6f} s: contact solve found no complementary set in {MAX_PIVOTS} pivots')
