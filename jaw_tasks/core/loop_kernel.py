"""The library closed loop as one compiled call: many steps of controller, box QP and simulator.

:func:`loop_kernel` runs steps ``start`` to ``stop`` of a task whose targets were sampled into
arrays beforehand. Each step is what :meth:`jaw_tasks.core.loop.Run.step` does with
``kernel='fused'`` and the ``active_set`` QP, without a Python object in between:

1. the state as the controller receives it (:meth:`jaw_sim.state.JawState.as_received`);
2. the target's checks (:func:`jaw_inverse.kernels.frame_check`, the force range);
3. the controller's step (:func:`jaw_inverse.fused.problem_kernel`: evaluation, KKT, P and q; then
   :func:`jaw_inverse.fused.qp_kernel`: the box QP hot-started as
   :class:`~jaw_inverse.fused.FusedController` starts it; what :func:`~jaw_inverse.fused.control_kernel`
   adds, its packed output and the predicted response, which the rows do not record, is skipped:
   8 % of the step, measured);
4. the simulator's step (:func:`jaw_sim.fused.step_kernel`);
5. the step's row of the time series, written into preallocated columns.

The same compiled pieces run in the same order on the same inputs, so the rows equal the fused
path's bit for bit (``tests/jaw_tasks/core/test_compiled_loop.py``). A failure stops the loop at
its step and is returned as a status (:data:`LOOP_TARGET` ...), which
:mod:`jaw_tasks.core.compiled_loop` turns into the reference path's exception.
"""
from __future__ import annotations

import numpy as np

from jaw_inverse.fused import problem_kernel, qp_kernel
from jaw_inverse.kernels import frame_check
from jaw_inverse.qp.active_set import OPTIMAL, monotonic_s
from jaw_sim.fused import STEP_OK, step_kernel
from jaw_sim.so3_kernels import jit, quaternion_from_matrix, through_quaternion

# Kernels (@jit) are typed by numba from their arguments at compile time, as in jaw_sim.kernels: their
# signatures carry `type: ignore[no-untyped-def]`; jaw_tasks.core.compiled_loop carries the annotated API.

#: Status codes of :func:`loop_kernel`: every step ran; a target failed its checks; the QP's P or q
#: is not valid; the QP failed (``failure_policy='raise'``); the simulator refused the step (detail:
#: :data:`jaw_sim.fused.STEP_BAD_ACTIVATION` ...).
LOOP_DONE, LOOP_TARGET, LOOP_PROBLEM, LOOP_QP_FAILED, LOOP_SIMULATION = 0, 1, 2, 3, 4


@jit
def _target_ok(R_t, p_t, v_t, w_t, xi, reference_point, max_displacement, max_force):  # type: ignore[no-untyped-def]
    """The numeric checks of :func:`jaw_inverse.targets.check_target` for a frame and force target."""
    finite, orthonormality, det, moved = frame_check(R_t, p_t, v_t, w_t, reference_point)
    if not finite or orthonormality > 1e-6 or det < 0 or moved > max_displacement:
        return False
    for f in xi:
        if not (abs(f) <= max_force):  # NaN fails
            return False
    return True


@jit
def loop_kernel(start, stop, state, sim, ctl, qp, targets, rows):  # type: ignore[no-untyped-def]
    """Run steps ``start`` .. ``stop - 1`` in place; return ``(status, step, detail)``.

    Parameters (tuples of arrays and numbers, built by :class:`jaw_tasks.core.compiled_loop.CompiledLoop`)
    ----------------------------------------------------------------------------------------------------
    state : (R, com, v, w, t, active)
        The simulator's state (t: array of 1) and unilateral active set, updated after each step.
    sim : (h, mass, static, unilateral, com_body, origin, incisor)
        The patient model: ``static`` is its :class:`~jaw_sim.evaluation.Evaluator`'s kernel data;
        ``origin`` and ``incisor`` index its landmarks.
    ctl : (mass, static, active, com_body, chase, frame_scale, impulse_scale, w_motion, w_force,
           normalize, l2, l1, w_damping, lower, upper, active_tol, max_iter, dual_tol, work, clock,
           hold, max_displacement, max_force, reference_point)
        The controller's model and QP settings (``hold``: ``failure_policy='hold_previous'``).
    qp : (previous, last_x, flags, side, x, problem, z)
        The controller's memory: previous activations, last solution (``flags[0]``: there is one,
        ``flags[1]``: hot start), working set; ``x`` and ``z`` receive the last step's QP solution,
        ``problem`` its P and q when they are not valid (:data:`LOOP_PROBLEM`).
    targets : (R_t, p_t, v_t, w_t, force_rows, xi)
        Per step: frame target (N, 3, 3), (N, 3) x 3; constraint-force rows (k,), targets (N, k) N.
    rows : the time-series columns, one row per step (see :func:`jaw_tasks.core.compiled_loop.new_rows`).

    Returns
    -------
    (status, step, detail)
        :data:`LOOP_DONE` and ``stop``, or the failure's status, the step it stopped at (that row is
        not written, except for :data:`LOOP_QP_FAILED`, whose QP columns are) and a detail code
        (the simulator's status for :data:`LOOP_SIMULATION`, the QP's for :data:`LOOP_QP_FAILED`).
    """
    R, com, v, w, t, sim_active = state
    h, mass, static, unilateral, com_body, origin, incisor = sim
    (mass_c, static_c, active_c, com_body_c, chase, frame_scale, impulse_scale, w_motion, w_force, normalize,
     l2, l1, w_damping, lower, upper, active_tol, max_iter, dual_tol, work, clock, hold, max_displacement,
     max_force, reference_point) = ctl
    previous, last_x, flags, side, x, problem, z = qp
    R_t, p_t, v_t, w_t, force_rows, xi = targets
    (t_s, quaternion, p_m, twist, incisor_m, activation, muscle_length, muscle_tension, muscle_active,
     constraint_force, scar_force, position_error, orientation_error, qp_code, qp_iterations, qp_time,
     compute_time, held, step_time) = rows
    points_b, lines, scars, body, cons_b, segs, seg_offset, landmarks_b, activation_map, offsets = static
    (points_c, lines_c, scars_c, body_c, cons_c, segs_c, seg_offset_c, landmarks_c, activation_map_c,
     offsets_c) = static_c
    n, nl, nc, nc_c = l1.shape[0], lines.shape[0], cons_b.shape[0], cons_c.shape[0]  # nc_c: the controller's
    nn = n * n + n
    base = offsets[-1]
    a = np.empty(n)  # the step's activations
    for i in range(start, stop):
        begin = monotonic_s(clock)
        # The state as received from a pose message (JawState.as_received).
        R_r = through_quaternion(R)
        com_r = (com - R @ com_body) + R_r @ com_body
        if not _target_ok(R_t[i], p_t[i], v_t[i], w_t[i], xi[i], reference_point, max_displacement, max_force):
            return LOOP_TARGET, i, 0
        hot = flags[1] != 0
        if flags[0] == 0:
            x[:] = lower
            start_tol = -1.0
            side[:] = 0
        else:
            x[:] = last_x
            start_tol = active_tol
        out = problem_kernel(R_r, com_r, v, w, h, mass_c, points_c, lines_c, scars_c, body_c, cons_c, segs_c,
                             seg_offset_c, landmarks_c, activation_map_c, offsets_c, active_c, com_body_c, R_t[i],
                             p_t[i], v_t[i], w_t[i], chase, frame_scale, True, force_rows, xi[i], impulse_scale,
                             w_motion, w_force, normalize, l2, l1, w_damping, previous)
        code, iterations, elapsed = qp_kernel(out, lower, upper, x, side, z, hot, start_tol, max_iter, dual_tol,
                                              work, clock, previous, a)
        if code == 0:
            problem[:] = out[:nn]
            return LOOP_PROBLEM, i, 0
        qp_code[i], qp_iterations[i], qp_time[i] = code, iterations, elapsed
        if code == OPTIMAL:
            last_x[:] = x
            flags[0], flags[1] = 1, 1
        else:
            flags[1] = 0
            if not hold:
                return LOOP_QP_FAILED, i, code
        previous[:] = a
        o = nn + 6 + 6 * n + nc_c + nc_c * n
        position_error[i], orientation_error[i] = out[o], out[o + 1]
        held[i] = 0.0 if code == OPTIMAL else 1.0
        compute_time[i] = monotonic_s(clock) - begin
        # The simulator's step from the true state.
        step = step_kernel(R, com, v, w, h, mass, points_b, lines, scars, body, cons_b, segs, seg_offset, landmarks_b,
                           activation_map, offsets, a, sim_active, unilateral, -1e-9, 1.0 + 1e-9)
        pose = base + 6 + 2 * nc + nl
        status = int(step[pose + 12])
        if status != STEP_OK:
            return LOOP_SIMULATION, i, status
        lines_out = step[offsets[0]:offsets[1]].reshape(nl, 10)
        landmarks = step[offsets[12]:offsets[13]].reshape(-1, 3)
        t_s[i] = t[0]
        quaternion[i] = quaternion_from_matrix(R)
        p_m[i] = landmarks[origin]
        twist[i, :3] = v
        twist[i, 3:] = w
        incisor_m[i] = landmarks[incisor]
        activation[i] = a
        k = base + 6
        for c in range(nc):
            constraint_force[i, c] = step[k + c] / h
            sim_active[c] = step[k + nc + c] > 0.5
        k += 2 * nc
        for j in range(nl):
            muscle_length[i, j] = lines_out[j, 0]
            muscle_active[i, j] = step[k + j]
            muscle_tension[i, j] = step[k + j] + lines_out[j, 3]
        scar_force[i] = step[offsets[1]:offsets[2]]
        # The next state (FusedSimulator.step).
        R[:, :] = step[pose:pose + 9].reshape(3, 3)
        com[:] = step[pose + 9:pose + 12]
        v[:] = step[base:base + 3]
        w[:] = step[base + 3:base + 6]
        t[0] = t[0] + h
        step_time[i] = monotonic_s(clock) - begin
    return LOOP_DONE, stop, 0
