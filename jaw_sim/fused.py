"""The simulator step as one compiled kernel: evaluation, KKT solve (with the unilateral active set), integration.

:class:`FusedSimulator` is a :class:`~jaw_sim.simulator.Simulator` whose :meth:`~FusedSimulator.step`
makes one call into :func:`step_kernel` instead of a chain of Python calls between kernels
(evaluation unpacking, ``A @ a``, the active-set loop, the record's products, the pose update).
It computes the same arithmetic as the reference :class:`~jaw_sim.simulator.Simulator` with the
same compiled pieces (:func:`~jaw_sim.kernels.prepare_step`, :func:`~jaw_sim.kernels.solve_kkt_split`,
:func:`~jaw_sim.kernels.integrate`), so its records agree with the reference to rounding (tests:
``tests/jaw_inverse/test_fused.py``). Everything else (``linearize``, ``evaluate``, ``reset``) is the reference.

Measured (``bench/bench_step.py``, medians in the closed loop, shared and loaded machine): ``step``
68 -> 43 µs (the reference against this class, same run); the kernel alone 11 µs.
"""
from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from jaw_sim.errors import SimulationError
from jaw_sim.kernels import integrate, prepare_step, solve_kkt_split
from jaw_sim.loads import PointLoad
from jaw_sim.simulator import ACTIVATION_TOLERANCE, Array, Simulator, StepRecord
from jaw_sim.so3_kernels import jit
from jaw_sim.state import JawState

# numba's on-disk cache of a kernel is invalidated only by a change of its own file, not of the kernels
# it calls: a change of jaw_sim.kernels' (or jaw_sim.spring_kernels') arrays must touch this file too
# (2026-12-17: scar rows gained the rest length and the model, jaw_sim.spring_kernels).
# Kernels (@jit) are typed by numba from their arguments at compile time, as in jaw_sim.kernels: their
# signatures carry `type: ignore[no-untyped-def]`; the classes below carry the annotated API.

#: Status codes of :func:`step_kernel` (last entry of its output).
STEP_OK, STEP_BAD_ACTIVATION, STEP_UNSETTLED, STEP_NON_FINITE = 0, 1, 2, 3


@jit
def step_kernel(R, com, v, w, h, mass, points_b, lines, scars, body, cons_b, segs, seg_offset, landmarks_b,  # type: ignore[no-untyped-def]
                activation_map, offsets, a, active, unilateral, lo, hi):
    """One semi-implicit step; returns one packed array.

    Layout: :func:`~jaw_sim.kernels.prepare_step`'s blocks (``offsets``), then the next twist (6),
    the constraint impulses (nc, N s), the active set after the step (nc, 0/1), the active line
    tensions (nl, N), the next pose (R (9), c (3)) and a status code (:data:`STEP_OK`, ...).
    ``active`` is the active set to start from.
    """
    nl, nc = lines.shape[0], cons_b.shape[0]
    base = offsets[-1]
    out = np.zeros(base + 6 + 2 * nc + nl + 12 + 1)
    status = base + 6 + 2 * nc + nl + 12
    for x in a:
        if not (x >= lo and x <= hi):
            out[status] = STEP_BAD_ACTIVATION
            return out
    out[:base] = prepare_step(R, com, v, w, h, mass, points_b, lines, scars, body, cons_b, segs, seg_offset,
                              landmarks_b, activation_map, offsets)
    na = a.shape[0]
    A = out[offsets[13]:offsets[14]].reshape(6, na)
    M_hat = out[offsets[6]:offsets[7]].reshape(6, 6)
    rhs = out[offsets[7]:offsets[8]]
    G = out[offsets[8]:offsets[9]].reshape(nc, 6)
    g = out[offsets[9]:offsets[10]]
    violation = out[offsets[10]:offsets[11]]
    impulse = (h * (A @ a)).reshape(6, 1)  # BLAS, as the reference's numpy product (same bits)
    free = np.ones(1)
    act = active.copy()
    any_unilateral = False
    for c in range(nc):
        any_unilateral |= unilateral[c]
    settled = False
    u = np.zeros(6)
    lam = np.zeros(nc)
    for _ in range(2 * nc + 1):
        us, ls = solve_kkt_split(M_hat, G, rhs, g, impulse, free, act)
        u[:] = us[:, 0]
        lam[:] = ls[:, 0]
        if not any_unilateral:
            settled = True
            break
        worst_pull, pull = np.inf, -1
        worst_pen, pen = np.inf, -1
        for c in range(nc):
            predicted = violation[c] + h * (G[c, 0] * u[0] + G[c, 1] * u[1] + G[c, 2] * u[2]
                                            + G[c, 3] * u[3] + G[c, 4] * u[4] + G[c, 5] * u[5])
            if act[c] and unilateral[c] and lam[c] < 0.0 and lam[c] < worst_pull:
                worst_pull, pull = lam[c], c
            if not act[c] and predicted < 0.0 and predicted < worst_pen:
                worst_pen, pen = predicted, c
        if pull < 0 and pen < 0:
            settled = True
            break
        if pull >= 0:
            act[pull] = False
        else:
            act[pen] = True
    if not settled:
        out[status] = STEP_UNSETTLED
        return out
    if not math.isfinite(u[0] * u[0] + u[1] * u[1] + u[2] * u[2] + u[3] * u[3] + u[4] * u[4] + u[5] * u[5]):
        out[status] = STEP_NON_FINITE
        return out
    k = base
    out[k:k + 6] = u
    k += 6
    out[k:k + nc] = lam
    k += nc
    for c in range(nc):
        out[k + c] = 1.0 if act[c] else 0.0
    k += nc
    lines_out = out[offsets[0]:offsets[1]].reshape(nl, 10)
    out[k:k + nl] = (activation_map @ a) * lines_out[:, 2]
    k += nl
    out[k:k + 12] = integrate(R, com, u, h)
    return out



@jit
def settle_kernel(R, com, v, w, t, h, mass, static, a, active, unilateral, lo, hi, max_steps, speed_tol):  # type: ignore[no-untyped-def]
    """Steps of :func:`step_kernel` with activations ``a`` until the speed ``|twist|`` is below ``speed_tol``.

    Returns ``(R, com, v, w, t, active, settled, status)``: the state (``t`` advanced by ``h`` per
    step, as :meth:`FusedSimulator.step` advances it) and active set after the last step, whether the
    speed fell below ``speed_tol``, and the last step's status (:data:`STEP_OK`, ...).
    """
    points_b, lines, scars, body, cons_b, segs, seg_offset, landmarks_b, activation_map, offsets = static
    nl, nc = lines.shape[0], cons_b.shape[0]
    base = offsets[-1]
    pose = base + 6 + 2 * nc + nl
    for _ in range(max_steps):
        out = step_kernel(R, com, v, w, h, mass, points_b, lines, scars, body, cons_b, segs, seg_offset,
                          landmarks_b, activation_map, offsets, a, active, unilateral, lo, hi)
        status = int(out[pose + 12])
        if status != STEP_OK:
            return R, com, v, w, t, active, False, status
        u = out[base:base + 6].copy()
        active = out[base + 6 + nc:base + 6 + 2 * nc] > 0.5
        R = out[pose:pose + 9].copy().reshape(3, 3)
        com = out[pose + 9:pose + 12].copy()
        v, w = u[:3].copy(), u[3:].copy()
        t = t + h
        if math.sqrt(np.dot(u, u)) < speed_tol:
            return R, com, v, w, t, active, True, STEP_OK
    return R, com, v, w, t, active, False, STEP_OK

class FusedSimulator(Simulator):
    """A :class:`~jaw_sim.simulator.Simulator` whose step is one compiled call (same results to rounding).

    Parameters are those of :class:`~jaw_sim.simulator.Simulator`.
    """

    def __init__(self, *args, **kwargs) -> None:  # type: ignore[no-untyped-def]
        super().__init__(*args, **kwargs)
        ev = self.evaluator
        self._blocks = ev._blocks
        nl, nc = self.model.muscle_law.max_force_N.shape[0], len(self.constraint_names)
        base = int(ev._offsets[-1])
        self._u = slice(base, base + 6)
        self._lam = slice(base + 6, base + 6 + nc)
        self._act = slice(base + 6 + nc, base + 6 + 2 * nc)
        self._tension = slice(base + 6 + 2 * nc, base + 6 + 2 * nc + nl)
        self._pose = base + 6 + 2 * nc + nl

    def warm_up(self) -> None:
        """Compile the step kernels now, the fused one included (a throwaway copy steps; this one is unchanged)."""
        super().warm_up()
        FusedSimulator(self.model, self.h_s, self._state).step(np.zeros(self.model.n_activations))

    def settle(self, speed_tol: float, max_steps: int) -> bool:
        """Step with zero activations until the speed is below ``speed_tol`` (m/s and rad/s combined).

        All steps in one compiled call (:func:`settle_kernel`): the steps of :meth:`step` with zero
        activations, the same arithmetic, without the records. Returns whether the speed fell below
        ``speed_tol`` within ``max_steps``; the state is that after the last step taken.

        Raises
        ------
        SimulationError
            A step failed (as :meth:`step` raises it), or the model has compliant contact (not in the kernel).
        """
        if self._compliance > 0.0:
            raise SimulationError(f'settle: compliant contact (contact_compliance_per_kg = {self._compliance!r}) '
                                  'is not in the compiled step; step the model instead')
        state, h = self._state, self.h_s
        zero = np.zeros(self.model.n_activations)
        try:
            R, com, v, w, t, active, settled, status = settle_kernel(
                state.R, state.com_m, state.v_m_s, state.omega_rad_s, state.t_s, h, self.model.mass_kg,
                self.evaluator._static,
                zero, self._active, self.unilateral, -ACTIVATION_TOLERANCE, 1.0 + ACTIVATION_TOLERANCE, max_steps,
                speed_tol)
        except np.linalg.LinAlgError as err:
            raise SimulationError(f't = {state.t_s:.6f} s: KKT system is singular ({err})') from err
        self._state = JawState(R, com, v, w, t)
        self._active = active
        self._evaluation = None
        if status != STEP_OK:
            what = 'unilateral constraint set did not settle' if status == STEP_UNSETTLED else \
                'non-finite velocity after the step'
            raise SimulationError(f't = {self._state.t_s:.6f} s: {what}')
        return bool(settled)

    def step(self, activations: Array, loads: Sequence[PointLoad] = ()) -> StepRecord:
        """Advance one step; see :meth:`jaw_sim.simulator.Simulator.step` (same record, same errors).

        The kernel has no external-load term and rigid contact only: a step with ``loads``, or of a
        model with compliant contact (``contact_compliance_per_kg > 0``), is the reference's step.
        """
        if loads or self._compliance > 0.0:
            return super().step(activations, loads)
        a = np.asarray(activations, dtype=float)
        n = self.model.n_activations
        if a.shape != (n,):
            self._check_activations(a)  # raises, naming the expected shape
        state, h = self._state, self.h_s
        try:
            out = step_kernel(state.R, state.com_m, state.v_m_s, state.omega_rad_s, h, self.model.mass_kg,
                              *self.evaluator._static, np.ascontiguousarray(a), self._active, self.unilateral,
                              -ACTIVATION_TOLERANCE, 1.0 + ACTIVATION_TOLERANCE)
        except np.linalg.LinAlgError as err:
            raise SimulationError(f't = {state.t_s:.6f} s: KKT system is singular ({err})') from err
        pose = self._pose
        status = out[pose + 12]
        if status != STEP_OK:
            if status == STEP_BAD_ACTIVATION:
                self._check_activations(a)
            what = 'unilateral constraint set did not settle' if status == STEP_UNSETTLED else \
                'non-finite velocity after the step'
            raise SimulationError(f't = {state.t_s:.6f} s: {what}')
        self._active = out[self._act] > 0.5
        self._evaluation = None
        b = self._blocks
        lines = out[b[0][0]].reshape(b[0][1])
        landmarks = out[b[12][0]].reshape(b[12][1])
        u = out[self._u]
        record = StepRecord(
            state.t_s, state.R, landmarks[self._origin], state.com_m, state.twist, landmarks[self._incisor],
            landmarks[self._condyle], a, lines[:, 0], lines[:, 1], out[self._tension], lines[:, 3],
            out[self._lam] / h, out[b[10][0]], out[b[1][0]])
        self._state = JawState(out[pose:pose + 9].reshape(3, 3), out[pose + 9:pose + 12], u[:3], u[3:], state.t_s + h)
        return record
