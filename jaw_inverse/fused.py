"""The controller's step as one compiled kernel: evaluation, KKT factorisation and back-solves, P and q.

:class:`FusedController` is a :class:`~jaw_inverse.controller.TrackingController` whose
:meth:`~FusedController.compute` builds the step's QP in one call into :func:`problem_kernel`
(:func:`~jaw_sim.kernels.prepare_step`, :func:`~jaw_sim.kernels.linear_response` for the free term
and the 13 activations, :func:`~jaw_inverse.kernels.frame_rows` and
:func:`~jaw_inverse.kernels.add_least_squares` for P and q) instead of a chain of Python calls with
an :class:`~jaw_sim.evaluation.Evaluation` and a :class:`~jaw_sim.simulator.Linearization` in
between. The QP is then solved by the configured backend exactly as the reference does
(``solver='active_set'``, :mod:`jaw_inverse.qp.active_set`, is the compiled one), and the
predicted twist and forces come from the same kernel call's second half (:func:`response_kernel`).
Same pieces, same order: the problems and activations agree with the reference to rounding
(``tests/jaw_inverse/test_fused.py``).

Point targets and models with compliant contact (``contact_compliance_per_kg > 0``) take the
reference path (:meth:`TrackingController.compute`); frame and constraint-force targets (every
task of :mod:`jaw_tasks.core.tasks`) of rigid-contact models take the fused one, also frames
measured at a stated point or with their own rotation weight (``StepTarget.frame_point_m``,
``rotation_weight_m``: motion capture; read as the reference reads them,
:meth:`TrackingController._frame_reading`). Measured in the controller node streaming at 67 Hz
(``bench/bench_graph_callbacks.py --stream --thread-time``): the node's callback 3.4x -> 2.3x the simulator's.

Measured (``bench/bench_step.py``, medians in the closed loop, shared and loaded machine, one run):
``compute`` 136 µs (reference, daqp) -> 96 µs (fused, daqp) -> 72 µs (fused, active_set).
"""
from __future__ import annotations

import time
from typing import Any

import numpy as np

from jaw_inverse.controller import ControlResult, TrackingController
from jaw_inverse.errors import SolverError
from jaw_inverse.kernels import add_least_squares, box_qp_valid, frame_rows
from jaw_inverse.qp.active_set import (
    OPTIMAL,
    STATUS_NAMES,
    ActiveSetSolver,
    monotonic_s,
    solve_from,
)
from jaw_inverse.qp.problem import SYMMETRY_RTOL, BoxQP, Solution
from jaw_inverse.targets import StepTarget, check_target
from jaw_sim.kernels import linear_response, prepare_step
from jaw_sim.so3_kernels import jit
from jaw_sim.state import JawState

# numba's on-disk cache of a kernel is invalidated only by a change of its own file, not of the kernels
# it calls: a change of jaw_sim.kernels' (or jaw_sim.spring_kernels') arrays must touch this file too
# (2026-12-17: scar rows gained the rest length and the model, jaw_sim.spring_kernels).
# Kernels (@jit) are typed by numba from their arguments at compile time, as in jaw_sim.kernels: their
# signatures carry `type: ignore[no-untyped-def]`; the classes below carry the annotated API.


@jit
def problem_kernel(R, com, v, w, h, mass, points_b, lines, scars, body, cons_b, segs, seg_offset, landmarks_b,  # type: ignore[no-untyped-def]
                   activation_map, offsets, active, com_body, R_t, p_t, v_t, omega_t, chase_time, frame_scale,
                   has_frame, force_rows, xi, impulse_scale, w_motion, w_force, normalize, l2, l1, w_damping,
                   previous):
    """The QP of one control step and the linear response it was built from, packed in one array.

    Layout (n activations, nc constraints): P (n x n), q (n), u0 (6), Hu (6 x n), lam0 (nc),
    Hlam (nc x n), |position error| (m), |orientation error| (rad). ``force_rows`` are the
    constraints with force targets ``xi`` (N); ``has_frame`` says whether ``R_t, p_t, v_t, omega_t``
    are a frame target.
    """
    n, nc = l1.shape[0], cons_b.shape[0]
    out = np.empty(n * n + n + 6 + 6 * n + nc + nc * n + 2)
    ev = prepare_step(R, com, v, w, h, mass, points_b, lines, scars, body, cons_b, segs, seg_offset,
                      landmarks_b, activation_map, offsets)
    u, lam = linear_response(ev[offsets[6]:offsets[7]].reshape(6, 6), ev[offsets[8]:offsets[9]].reshape(nc, 6),
                             ev[offsets[7]:offsets[8]], ev[offsets[9]:offsets[10]],
                             ev[offsets[13]:offsets[14]].reshape(6, n), h, active)
    P = out[:n * n].reshape(n, n)
    q = out[n * n:n * n + n]
    P[:, :] = l2
    for i in range(n):
        q[i] = l1[i] - w_damping * previous[i]
    Hu = np.ascontiguousarray(u[:, 1:])
    position_error = orientation_error = 0.0
    if has_frame:
        J = np.empty((6, 6))
        v_star = np.empty(6)
        position_error, orientation_error = frame_rows(R, com, com_body, R_t, p_t, v_t, omega_t, chase_time,
                                                       frame_scale, J, v_star)
        add_least_squares(P, q, J @ Hu, v_star - J @ np.ascontiguousarray(u[:, 0]), w_motion, normalize)
    k = force_rows.shape[0]
    if k > 0:
        H = np.empty((k, n))
        b = np.empty(k)
        for r in range(k):
            c = force_rows[r]
            for j in range(n):
                H[r, j] = impulse_scale * lam[c, j + 1]
            b[r] = impulse_scale * (h * xi[r] - lam[c, 0])
        add_least_squares(P, q, H, b, w_force, normalize)
    o = n * n + n
    out[o:o + 6] = u[:, 0]
    o += 6
    out[o:o + 6 * n] = Hu.ravel()
    o += 6 * n
    out[o:o + nc] = lam[:, 0]
    o += nc
    for c in range(nc):
        for j in range(n):
            out[o + c * n + j] = lam[c, j + 1]
    o += nc * n
    out[o], out[o + 1] = position_error, orientation_error
    return out


@jit
def response_kernel(u0, Hu, lam0, Hlam, a, h):  # type: ignore[no-untyped-def]
    """Predicted twist ``u0 + Hu a`` (6) and constraint forces ``(lam0 + Hlam a) / h`` (nc, N), packed."""
    nc = lam0.shape[0]
    out = np.empty(6 + nc)
    out[:6] = u0 + Hu @ a
    out[6:] = (lam0 + Hlam @ a) / h
    return out


@jit
def qp_kernel(problem, lb, ub, x, side, z, hot, active_tol, max_iter, dual_tol, work, clock, previous, a):  # type: ignore[no-untyped-def]
    """The box QP of :func:`problem_kernel`'s ``problem`` (P, q first), and the step's activations into ``a``.

    Checks P and q (:func:`~jaw_inverse.kernels.box_qp_valid`), solves by
    :func:`~jaw_inverse.qp.active_set.solve_from` from ``x`` and ``side`` (updated in place; ``z``
    receives the multipliers), then ``a`` = ``x`` clipped to the box, or ``previous`` if the solve
    failed. Returns ``(status, iterations, QP solve time (s))``; status 0: P or q not valid (see
    :meth:`BoxQP.check`; nothing solved, ``a`` untouched).
    """
    n = lb.shape[0]
    P, q = problem[:n * n].reshape(n, n), problem[n * n:n * n + n]
    if not box_qp_valid(P, q, lb, ub, SYMMETRY_RTOL):
        return 0, 0, 0.0
    start = monotonic_s(clock)
    code, iterations = solve_from(P, q, lb, ub, x, side, z, hot, active_tol, max_iter, dual_tol, work)
    elapsed = monotonic_s(clock) - start
    if code == OPTIMAL:
        for i in range(n):
            a[i] = min(max(x[i], lb[i]), ub[i])
    else:
        a[:] = previous
    return code, iterations, elapsed


@jit
def control_kernel(R, com, v, w, h, mass, points_b, lines, scars, body, cons_b, segs, seg_offset, landmarks_b,  # type: ignore[no-untyped-def]
                   activation_map, offsets, active, com_body, R_t, p_t, v_t, omega_t, chase_time, frame_scale,
                   has_frame, force_rows, xi, impulse_scale, w_motion, w_force, normalize, l2, l1, w_damping,
                   previous, lb, ub, x, side, hot, active_tol, max_iter, dual_tol, work, clock):
    """:func:`problem_kernel`, then the QP (:func:`qp_kernel`), then the response.

    Appended to :func:`problem_kernel`'s layout: x (n), z (n), activations (n; ``previous`` if the
    solve failed), predicted twist (6), forces (nc, N), then status code (0: P or q not valid,
    see :meth:`BoxQP.check`), iterations, QP solve time (s). ``x`` and ``side`` are the start
    and are updated in place.
    """
    n, nc = l1.shape[0], cons_b.shape[0]
    problem = problem_kernel(R, com, v, w, h, mass, points_b, lines, scars, body, cons_b, segs, seg_offset,
                             landmarks_b, activation_map, offsets, active, com_body, R_t, p_t, v_t, omega_t,
                             chase_time, frame_scale, has_frame, force_rows, xi, impulse_scale, w_motion, w_force,
                             normalize, l2, l1, w_damping, previous)
    m = problem.shape[0]
    out = np.zeros(m + 3 * n + 6 + nc + 3)
    out[:m] = problem
    a = out[m + 2 * n:m + 3 * n]
    code, iterations, elapsed = qp_kernel(problem, lb, ub, x, side, out[m + n:m + 2 * n], hot, active_tol, max_iter,
                                          dual_tol, work, clock, previous, a)
    if code == 0:
        return out
    out[-1] = elapsed
    out[-3], out[-2] = code, iterations
    out[m:m + n] = x
    o = n * n + n
    response = response_kernel(out[o:o + 6], out[o + 6:o + 6 + 6 * n].reshape(6, n),
                               out[o + 6 + 6 * n:o + 6 + 6 * n + nc],
                               out[o + 6 + 6 * n + nc:o + 6 + 6 * n + nc + nc * n].reshape(nc, n), a, h)
    out[m + 3 * n:m + 3 * n + 6 + nc] = response
    return out


class FusedController(TrackingController):
    """A :class:`~jaw_inverse.controller.TrackingController` whose step is one compiled call.

    With ``solver='active_set'`` the QP is solved in the same call (:func:`control_kernel`);
    with another backend the QP is built in one call (:func:`problem_kernel`) and solved by that
    backend as the reference does. Parameters are those of
    :class:`~jaw_inverse.controller.TrackingController`; the results are the reference's bit for bit
    (``tests/jaw_inverse/test_fused.py``).
    """

    def __init__(self, *args, **kwargs) -> None:  # type: ignore[no-untyped-def]
        super().__init__(*args, **kwargs)
        n, nc = self.model.n_activations, len(self.model.constraint_names)
        self._active = ~self._predictor.unilateral
        self._no_frame = np.zeros(3), np.eye(3)
        o = n * n + n
        self._layout = (n, nc, n * n, o, o + 6, o + 6 + 6 * n, o + 6 + 6 * n + nc, o + 6 + 6 * n + nc + nc * n + 2)
        self._chase_s = self.config.chase_time_s or self.h_s
        self._no_rows = np.zeros(0, dtype=np.intp)
        self._clock = np.zeros(2, dtype=np.int64)
        #: The solver when it runs inside :func:`control_kernel` (``solver='active_set'``), else None.
        self._kernel_solver = self._solver if isinstance(self._solver, ActiveSetSolver) else None

    def _kernel_args(self, state: JawState, target: StepTarget) -> tuple[Any, ...]:
        """Arguments of :func:`problem_kernel` for one step."""
        cfg = self.config
        frame = target.frame
        zero, eye = self._no_frame
        R_t, p_t, v_t, w_t = (eye, zero, zero, zero) if frame is None else frame
        com_b, scale = self.model.com_body_m, self._frame_scale
        if frame is not None:  # measured at a point, with a rotation weight: the reference's reading
            p_t, v_t, com_b, scale = self._frame_reading(frame, target)
        forces_N = target.constraint_forces_N
        if forces_N:
            rows = self._rows_of(tuple(forces_N), self.model.constraint_names)
            xi = np.array(list(forces_N.values()), dtype=float)
        else:
            rows, xi = self._no_rows, zero[:0]
        return (state.R, state.com_m, state.v_m_s, state.omega_rad_s, self.h_s, self.model.mass_kg,
                *self._predictor.evaluator._static, self._active, com_b,
                np.asarray(R_t, dtype=float), np.asarray(p_t, dtype=float), np.asarray(v_t, dtype=float),
                np.asarray(w_t, dtype=float), self._chase_s, scale, frame is not None,
                rows, xi, self._impulse_scale, cfg.w_motion, cfg.w_force, self._normalize, self._l2,
                self._l1, cfg.w_damping, self._previous)

    def _solve_in_kernel(self, solver: ActiveSetSolver, args: tuple[Any, ...]) -> tuple[Any, ...]:
        """Problem, solution, activations, twist and forces from :func:`control_kernel`.

        Starts as :meth:`ActiveSetSolver.solve` would with ``warm_start = self._last_x``: hot
        (keep the working set) if that is the solver's last solution, else warm from it, or cold.
        """
        n, _, o_q, o_u = self._layout[:4]
        m = self._layout[-1]
        hot = solver._last is not None and self._last_x is solver._last.x
        if self._last_x is None:
            x, active_tol = self.lower.copy(), -1.0
            solver._side[:] = 0
        else:
            x, active_tol = np.array(self._last_x, dtype=np.float64), solver.active_tol
        out = control_kernel(*args, self.lower, self.upper, x, solver._side, hot, active_tol, solver.max_iter,
                             solver.dual_tol, solver._work, self._clock)
        problem = BoxQP(out[:o_q].reshape(n, n), out[o_q:o_u], self.lower, self.upper)
        code = int(out[-3])
        if code == 0:
            problem.check()  # raises ProblemError naming the defect
        solution = solver._finish(Solution(x, STATUS_NAMES[code], code == OPTIMAL, int(out[-2]), float(out[-1]),
                                           out[m + n:m + 2 * n], solver.name, {'backend_status': code}))
        return problem, solution, out[m + 2 * n:m + 3 * n], out[m + 3 * n:m + 3 * n + 6], out[m + 3 * n + 6:-3], out

    def _solve_by_backend(self, args: tuple[Any, ...]) -> tuple[Any, ...]:
        """:func:`problem_kernel`, the backend's solve, then :func:`response_kernel`."""
        n, nc, o_q, o_u, o_hu, o_lam, o_hlam, _ = self._layout
        out = problem_kernel(*args)
        problem = BoxQP(out[:o_q].reshape(n, n), out[o_q:o_u], self.lower, self.upper)
        solution = self._solver.solve(problem, warm_start=self._last_x)
        activations = solution.x.clip(self.lower, self.upper) if solution.found else self._previous.copy()
        response = response_kernel(out[o_u:o_hu], out[o_hu:o_lam].reshape(6, n), out[o_lam:o_hlam],
                                   out[o_hlam:o_hlam + nc * n].reshape(nc, n), activations, self.h_s)
        return problem, solution, activations, response[:6], response[6:], out

    def set_chase_time(self, chase_time_s: float) -> None:
        """As :meth:`TrackingController.set_chase_time`; the kernel reads it from the next step on."""
        super().set_chase_time(chase_time_s)
        self._chase_s = self.config.chase_time_s or self.h_s

    def compute(self, state: JawState, target: StepTarget) -> ControlResult:
        """Activations for the step from ``state`` towards ``target``; see :meth:`TrackingController.compute`."""
        if target.points or self._predictor._compliance > 0.0:
            # not in the kernel: point targets, compliant contact
            return super().compute(state, target)
        start = time.perf_counter()
        cfg = self.config
        check_target(target, self.model.constraint_names, max_displacement_m=cfg.max_target_displacement_m,
                     max_force_N=cfg.max_target_force_N, reference_point_m=self._incisor_b)
        args = self._kernel_args(state, target)
        kernel_solver = self._kernel_solver
        problem, solution, activations, twist, forces, out = (
            self._solve_by_backend(args) if kernel_solver is None else self._solve_in_kernel(kernel_solver, args))
        held = not solution.found
        if held:
            if cfg.failure_policy == 'raise':
                raise SolverError(f't = {state.t_s:.6f} s: QP solve failed with status {solution.status!r} '
                                  f'({solution.solver}, {solution.iterations} iterations)', solution)
        else:
            self._last_x = solution.x
        self._previous = activations
        force_error = np.zeros(forces.shape[0])
        for name, target_N in target.constraint_forces_N.items():
            i = self.model.constraint_names.index(name)
            force_error[i] = forces[i] - target_N
        o = self._layout[-1]
        return ControlResult(activations, solution, problem, held, float(out[o - 2]), float(out[o - 1]),
                             twist, forces, force_error, time.perf_counter() - start)
