"""A compiled primal active-set backend of the box QP (``'active_set'``).

The method is the one :class:`~jaw_inverse.qp.osqp_backend.RefinedOsqpSolver` refines with, run
from the previous step's working set instead of an osqp iterate, and compiled: each iteration
solves the reduced system ``P_FF d_F = -g_F`` on the free set F by a Cholesky factorisation
written out in the kernel (n = 13: no LAPACK call, no allocation), then either steps to the first
bound in the way, or releases the bound whose multiplier has the wrong sign, until the KKT
conditions hold to rounding.

Measured (``bench/bench_step.py``, REST->OPEN and clench, hot start, median): 2.0 µs per solve inside
the fused controller's kernel against 21.6 µs per daqp ``solve`` call (its Python wrapper, validation
and workspace update included); 1 iteration (median). Both agree with scipy's BVLS as closely as each
other (the bench prints the three differences: ~1e-8 on REST->OPEN, ~2e-7 on the clench, the
conditioning floor of these problems, cond(P) ~ 1e10).

:func:`solve_box_qp` is the kernel; :mod:`jaw_inverse.fused` calls it inside the compiled
controller step, and :class:`ActiveSetSolver` wraps it in the :class:`BoxQPSolver` interface.
"""
from __future__ import annotations

import math
import time
from typing import Any, ClassVar

import numpy as np
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from jaw_inverse.errors import SettingError
from jaw_inverse.qp.problem import Array, BoxQP, BoxQPSolver, Solution, check_settings
from jaw_sim.so3_kernels import jit

# Kernels (@jit) are typed by numba from their arguments at compile time, as in jaw_sim.kernels: their
# signatures carry `type: ignore[no-untyped-def]`; the classes below carry the annotated API.

#: Kernel status codes and their :data:`~jaw_inverse.qp.problem.STATUSES` names.
OPTIMAL, MAX_ITER, NON_CONVEX = 1, -4, -5
STATUS_NAMES = {OPTIMAL: 'optimal', MAX_ITER: 'max_iter', NON_CONVEX: 'non_convex'}


@intrinsic
def _clock_gettime(typingctx, clock_id, buffer):  # type: ignore[no-untyped-def]
    """Libc's ``clock_gettime(clock_id, buffer)`` called from compiled code (by name, so the kernel caches)."""
    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        fnty = ir.FunctionType(ir.IntType(32), [ir.IntType(32), ir.IntType(8).as_pointer()])
        return builder.call(cgutils.get_or_insert_function(builder.module, fnty, 'clock_gettime'), args)
    return types.int32(types.int32, types.voidptr), codegen


@jit
def monotonic_s(buffer):  # type: ignore[no-untyped-def]
    """``time.monotonic()`` inside a kernel (CLOCK_MONOTONIC, s); ``buffer``: int64 scratch of length 2."""
    _clock_gettime(np.int32(1), buffer.ctypes.data)
    return buffer[0] + 1e-9 * buffer[1]


@jit
def start_working_set(x, lb, ub, active_tol, side):  # type: ignore[no-untyped-def]
    """Working set of a warm start: ``side`` = -1 / +1 where ``x`` is within ``active_tol (ub - lb)`` of lb / ub.

    ``x`` is moved onto those bounds and clipped into the box (the method needs a feasible start).
    """
    for i in range(x.shape[0]):
        slack = active_tol * (ub[i] - lb[i])
        if x[i] - lb[i] <= slack:
            side[i], x[i] = -1, lb[i]
        elif ub[i] - x[i] <= slack:
            side[i], x[i] = 1, ub[i]
        else:
            side[i] = 0


@jit
def solve_box_qp(P, q, lb, ub, x, side, z, max_iter, dual_tol, work):  # type: ignore[no-untyped-def]
    """Minimise ``x'Px/2 + q'x`` on ``lb <= x <= ub`` from the feasible ``x`` and working set ``side``.

    ``x`` and ``side`` (-1 at lb, +1 at ub, 0 free; int) are updated in place and ``z`` receives
    ``-(P x + q)`` on the bounds of the working set (0 elsewhere). ``work`` is scratch space of
    shape (>= n + 3, n). A multiplier counts as wrongly signed beyond ``dual_tol`` times
    ``|q|_2 + |P|_F (|lb|^2 + |ub|^2)^(1/2)`` (as in ``osqp_refined``).

    Returns
    -------
    (status, iterations)
        ``OPTIMAL``, ``MAX_ITER`` or ``NON_CONVEX`` (a reduced matrix is not positive definite),
        and the number of reduced solves plus releases (``x`` and ``z`` are NaN when ``NON_CONVEX``).
    """
    n = q.shape[0]
    L = work[:n]
    grad, step, free = work[n], work[n + 1], work[n + 2]
    qq = pp = bb = 0.0
    for i in range(n):
        qq += q[i] * q[i]
        bb += lb[i] * lb[i] + ub[i] * ub[i]
        for j in range(n):
            pp += P[i, j] * P[i, j]
    tol = dual_tol * (math.sqrt(qq) + math.sqrt(pp * bb))
    for iteration in range(1, max_iter + 1):
        for i in range(n):
            acc = q[i]
            for j in range(n):
                acc += P[i, j] * x[j]
            grad[i] = acc
        nf = 0
        for i in range(n):
            if side[i] == 0:
                free[nf] = i
                nf += 1
        if nf > 0:
            # Cholesky P_FF = L L^T, then L L^T d = -g_F.
            for a in range(nf):
                ia = int(free[a])
                for b in range(a + 1):
                    ib = int(free[b])
                    s = P[ia, ib]
                    for k in range(b):
                        s -= L[a, k] * L[b, k]
                    if a == b:
                        if not s > 0.0:  # no iterate exists: NaN, as the other backends
                            x[:] = np.nan
                            z[:] = np.nan
                            return NON_CONVEX, iteration
                        L[a, a] = math.sqrt(s)
                    else:
                        L[a, b] = s / L[b, b]
            for a in range(nf):
                s = -grad[int(free[a])]
                for k in range(a):
                    s -= L[a, k] * step[k]
                step[a] = s / L[a, a]
            for a in range(nf - 1, -1, -1):
                s = step[a]
                for k in range(a + 1, nf):
                    s -= L[k, a] * step[k]
                step[a] = s / L[a, a]
            # Ratio test: the largest feasible step in [0, 1] and the bound that blocks it.
            alpha, block = 1.0, -1
            for a in range(nf):
                i, d = int(free[a]), step[a]
                target = x[i] + d
                if target < lb[i] or target > ub[i]:
                    room = ((lb[i] if d < 0.0 else ub[i]) - x[i]) / d
                    if block < 0 or room < alpha:
                        alpha, block = room, a
            alpha = max(alpha, 0.0)
            for a in range(nf):
                x[int(free[a])] += alpha * step[a]
            if block >= 0:  # a bound is in the way: add it, stay on the new face
                j = int(free[block])
                side[j] = -1 if step[block] < 0.0 else 1
                x[j] = lb[j] if side[j] < 0 else ub[j]
                continue
            for i in range(n):
                acc = q[i]
                for j in range(n):
                    acc += P[i, j] * x[j]
                grad[i] = acc
        worst, j = 0.0, -1
        for i in range(n):
            wrong = side[i] * grad[i] if lb[i] < ub[i] else 0.0  # > 0: multiplier -grad of the wrong sign
            if j < 0 or wrong > worst:
                worst, j = wrong, i
        if worst <= tol:
            _multipliers(P, q, x, side, z)
            return OPTIMAL, iteration
        side[j] = 0
    _multipliers(P, q, x, side, z)
    return MAX_ITER, max_iter


@jit
def _multipliers(P, q, x, side, z):  # type: ignore[no-untyped-def]
    """``z = -(P x + q)`` on the working set, 0 on the free variables."""
    n = q.shape[0]
    for i in range(n):
        if side[i] == 0:
            z[i] = 0.0
        else:
            acc = q[i]
            for j in range(n):
                acc += P[i, j] * x[j]
            z[i] = -acc


@jit
def solve_from(P, q, lb, ub, x, side, z, hot, active_tol, max_iter, dual_tol, work):  # type: ignore[no-untyped-def]
    """:func:`solve_box_qp` after :func:`start_working_set` unless ``hot`` (keep ``side``, clip ``x``)."""
    if hot:
        for i in range(q.shape[0]):
            x[i] = lb[i] if side[i] < 0 else (ub[i] if side[i] > 0 else min(max(x[i], lb[i]), ub[i]))
    else:
        start_working_set(x, lb, ub, active_tol, side)
    return solve_box_qp(P, q, lb, ub, x, side, z, max_iter, dual_tol, work)


class ActiveSetSolver(BoxQPSolver):
    """Compiled primal active set (exact up to rounding), warm- or hot-started.

    Parameters
    ----------
    n : int
        Problem size.
    validate : bool
        See :class:`BoxQPSolver`.
    **settings
        ============== ======== ======================================================
        name           default  meaning
        ============== ======== ======================================================
        active_tol     1e-9     a warm start's bound counts as active within
                                ``active_tol * (ub - lb)``; a cold start begins at
                                ``lb`` with every variable free
        max_iter       100      iterations (reduced solves plus releases) before
                                ``'max_iter'``
        dual_tol       1e-17    relative tolerance of a wrongly signed multiplier (see
                                :func:`solve_box_qp`; ``osqp_refined``'s default)
        ============== ======== ======================================================
    """

    name = 'active_set'
    DEFAULTS: ClassVar[dict[str, Any]] = {'active_tol': 1e-9, 'max_iter': 100, 'dual_tol': 1e-17}

    def __init__(self, n: int, validate: bool = True, **settings: Any) -> None:
        super().__init__(n, validate)
        check_settings(self.name, settings, set(self.DEFAULTS))
        given = {**self.DEFAULTS, **settings}
        max_iter, dual_tol = given['max_iter'], given['dual_tol']
        if not isinstance(max_iter, (int, np.integer)) or max_iter < 1:
            raise SettingError(f'max_iter must be an int >= 1; got {max_iter!r}')
        if not 0.0 <= dual_tol < 1.0:
            raise SettingError(f'dual_tol must be in [0, 1); got {dual_tol!r}')
        self.active_tol, self.max_iter, self.dual_tol = float(given['active_tol']), int(max_iter), float(dual_tol)
        self._side = np.zeros(self.n, dtype=np.int64)
        self._work = np.empty((self.n + 3, self.n))

    def solve(self, problem: BoxQP, warm_start: Array | None = None) -> Solution:
        """Solve; see :meth:`BoxQPSolver.solve` (hot: the last working set is kept)."""
        start = time.perf_counter()
        hot = self._start(problem, warm_start) is not None
        x = problem.lb.copy() if warm_start is None else np.array(warm_start, dtype=np.float64)
        if warm_start is None:
            self._side[:] = 0
        z = np.empty(self.n)
        code, iterations = solve_from(problem.P, problem.q, problem.lb, problem.ub, x, self._side, z,
                                      hot, self.active_tol if warm_start is not None else -1.0,
                                      self.max_iter, self.dual_tol, self._work)
        status = STATUS_NAMES[code]
        return self._finish(Solution(x, status, code == OPTIMAL, iterations, time.perf_counter() - start, z,
                                     self.name, {'backend_status': code}))
