r"""The paper's QP extended: one-sided constraints that only push, and excitation-activation dynamics.

:class:`ExtendedController` is a :class:`~jaw_inverse.controller.TrackingController` for the two
settings beyond the paper (:attr:`~jaw_inverse.settings.ControllerConfig.extensions`); the formulation
is stated in ``docs/controller.md`` (section "One-sided constraints and activation dynamics").

**One-sided constraints** (``unilateral_constraints``). Each one is, in a step, *engaged* (in the KKT
system; its impulse ``lam_c = lam0_c + Hlam_c a`` must stay >= 0) or *open* (out of the KKT system;
its predicted gap ``d_c + h G_c (u0 + Hu a)`` must stay >= 0). Both are linear inequalities in the
activations from the same linearisation that gives the force targets, so every contact mode is one
convex QP (:class:`~jaw_inverse.qp.inequality.InequalityQP`, solved by daqp). For one contact the two
sets are complementary (open, ``gap = -h D lam_engaged`` with ``D > 0``), so the modes' feasible sets
cover the activations: the step's problem is the QP with complementarity constraints over all of them,
and it is solved exactly by enumerating the ``2^k`` modes of the ``k`` one-sided constraints of the
model and taking the optimal solution of the lowest objective (the QP's, with the least-squares constants
that depend on the mode through ``u0`` and ``lam0``). A multiplier test would not do: an engaged mode's
optimum can be interior (pushing) while opening would track better (the condyle held on the wall).

Every solution is consistent: engaged one-sided constraints push with at least
:data:`CONTACT_FORCE_MARGIN_N`, open ones keep at least :data:`GAP_MARGIN_M`, so the forward step
(same model) takes the same contact mode. If no mode's QP is optimal the failure is reported
(:class:`~jaw_inverse.errors.SolverError` or a held step, by ``failure_policy``), never replaced by a
bilateral solve.

**Activation dynamics** (``activation_dynamics='first_order'``). The muscles apply
``a+ = f(a, u)`` (:mod:`jaw_inverse.activation`), strictly increasing in the excitation ``u``, so the
QP over excitations ``u`` in ``[lb, ub]`` is the QP over ``a+`` in ``[f(a, lb), f(a, ub)]``; it is
solved in ``a+`` (the box moves with ``a``; the motion and force terms are those of ``a+``, exactly) and
the excitations are recovered by the exact inverse (:attr:`ExtendedController.excitations`).
"""
from __future__ import annotations

import itertools

import numpy as np
from numpy.typing import NDArray

from jaw_inverse.activation import ActivationDynamics
from jaw_inverse.controller import ControlResult, TrackingController
from jaw_inverse.errors import ControllerConfigError
from jaw_inverse.fused import FusedController
from jaw_inverse.qp.inequality import DaqpInequalitySolver, InequalityQP
from jaw_inverse.qp.problem import BoxQP, Solution
from jaw_inverse.settings import ControllerConfig
from jaw_inverse.targets import StepTarget
from jaw_sim.errors import SimulationError
from jaw_sim.evaluation import Evaluation
from jaw_sim.kernels import linear_response
from jaw_sim.model import JawModel
from jaw_sim.simulator import Linearization
from jaw_sim.state import JawState

Array = NDArray[np.float64]
Mask = NDArray[np.bool_]

#: Engaged one-sided constraints push with at least this force, N, and open ones keep at least this
#: gap, m: margins that keep the forward step's active set (exact zero thresholds) off its degenerate
#: edge (force and gap both 0), where rounding alone would flip it.
CONTACT_FORCE_MARGIN_N = 1e-3
GAP_MARGIN_M = 1e-9


def make_controller(model: JawModel, h_s: float, config: ControllerConfig, fused: bool = True) -> TrackingController:
    """The controller for ``config``: :class:`ExtendedController` when an extension is on, else the paper's.

    Parameters
    ----------
    model, h_s, config
        As :class:`~jaw_inverse.controller.TrackingController`.
    fused : bool
        Paper's QP only: :class:`~jaw_inverse.fused.FusedController` (True) or the reference class.
    """
    if config.extensions:
        return ExtendedController(model, h_s, config)
    return (FusedController if fused else TrackingController)(model, h_s, config)


class ExtendedController(TrackingController):
    """The tracking controller with one-sided constraints and/or activation dynamics (module docstring).

    Parameters are those of :class:`~jaw_inverse.controller.TrackingController`.

    Raises
    ------
    ControllerConfigError
        One-sided constraints with a box-only solver
        (``'active_set'``, ``'osqp'``, ``'osqp_refined'``) or with compliant contact.
    """

    computes_extensions = True

    def __init__(self, model: JawModel, h_s: float, config: ControllerConfig | None = None) -> None:
        super().__init__(model, h_s, config)
        cfg, names = self.config, model.constraint_names
        self.one_sided: Mask = np.array([n in cfg.unilateral_constraints for n in names], dtype=bool)
        self._contacts = self.one_sided.any()
        if self._contacts and cfg.solver != 'daqp':
            raise ControllerConfigError(
                f"unilateral_constraints: one-sided constraints are general linear inequalities, solved by "
                f"solver 'daqp' only; {cfg.solver!r} solves box QPs")
        if self._contacts and model.config.contact_compliance_per_kg > 0.0:
            raise ControllerConfigError(
                f'unilateral_constraints: one-sided constraints need rigid contact; the controller model has '
                f'contact_compliance_per_kg = {model.config.contact_compliance_per_kg!r} (allowed: 0)')
        self.dynamics = (ActivationDynamics(cfg.activation_time_constant_s, cfg.deactivation_time_constant_s)
                         if cfg.activation_dynamics == 'first_order' else None)
        self._inequality_solver = DaqpInequalitySolver()
        self._engaged: Mask = ~self.one_sided
        self._excitations = np.zeros(model.n_activations)

    @property
    def excitations(self) -> Array:
        """Excitations of the last step (the activations themselves without activation dynamics)."""
        return self._excitations

    @property
    def engaged(self) -> Mask:
        """Constraints in the KKT system in the chosen mode of the last step (bilateral ones always)."""
        return self._engaged

    def warm_up(self) -> None:
        """See :meth:`TrackingController.warm_up`; the contact mode and excitations are kept too."""
        engaged, excitations = self._engaged, self._excitations
        super().warm_up()
        self._engaged, self._excitations = engaged, excitations

    def reset(self, activations: Array | None = None) -> None:
        """Forget the previous step; one-sided constraints start open, as in the simulator."""
        super().reset(activations)
        self._engaged = ~self.one_sided

    def _linearize(self, ev: Evaluation, engaged: Mask) -> Linearization:
        """The affine response with the constraints ``engaged`` in the KKT system."""
        try:
            u, lam = linear_response(ev.M_hat, ev.G, ev.rhs_free, ev.g, ev.A, self.h_s, engaged)
        except np.linalg.LinAlgError as err:
            raise SimulationError(f't = {ev.state.t_s:.6f} s: KKT system is singular ({err})') from err
        return Linearization(u[:, 0], u[:, 1:], lam[:, 0], lam[:, 1:], self.h_s, self.model.constraint_names,
                             engaged.copy())

    def _box(self) -> tuple[Array, Array]:
        """Bounds of this step's QP variables: the activations reachable from the previous ones."""
        if self.dynamics is None:
            return self.lower, self.upper
        return self.dynamics.reachable(self._previous, self.lower, self.upper, self.h_s)

    def _rows(self, ev: Evaluation, lin: Linearization, engaged: Mask) -> tuple[Array, Array]:
        """Rows ``C a >= c_lb`` of the one-sided constraints: push if engaged, no penetration if open."""
        idx = np.flatnonzero(self.one_sided)
        h = self.h_s
        gap_rows = h * (ev.G[idx] @ lin.Hu)
        gap_lb = -(ev.violation_m[idx] + h * (ev.G[idx] @ lin.u0))
        on = engaged[idx][:, None]
        C = np.where(on, lin.Hlam[idx], gap_rows)
        c_lb = np.where(on[:, 0], h * CONTACT_FORCE_MARGIN_N - lin.lam0[idx], gap_lb + GAP_MARGIN_M)
        s = np.where(on[:, 0], self._impulse_scale, self._v_scale / h)  # impulses in the preset's units, gaps as speeds
        return s[:, None] * C, s * c_lb

    def _mode_constant(self, lin: Linearization, target: StepTarget, motion: tuple[Array, Array] | None) -> float:
        """The constant ``w/2 ||b||^2`` of the least-squares terms that :meth:`build_problem` leaves out.

        It depends on the contact mode through ``u0`` and ``lam0``, so modes are compared with it added.
        ``motion``: the stacked motion rows and desired velocities of the step (None: no movement target).
        """
        cfg = self.config
        constant = 0.0
        terms: list[tuple[Array, Array, float]] = []
        if motion is not None:
            J, desired = motion
            terms.append((J @ lin.Hu, desired - J @ lin.u0, cfg.w_motion))
        if target.constraint_forces_N:
            idx = self._rows_of(tuple(target.constraint_forces_N), lin.constraint_names)
            xi = np.array(list(target.constraint_forces_N.values()), dtype=float)
            s = self._impulse_scale
            terms.append((s * lin.Hlam[idx], s * (self.h_s * xi - lin.lam0[idx]), cfg.w_force))
        for H, b, weight in terms:
            norm2 = float(np.sum(H * H)) if self._normalize else 0.0
            constant += 0.5 * (weight / norm2 if norm2 > 0.0 else weight) * float(b @ b)
        return constant

    def _solve_modes(self, state: JawState, target: StepTarget, ev: Evaluation, lower: Array,
                     upper: Array) -> tuple[InequalityQP, Solution, Linearization, float, float]:
        """Every contact mode's QP (module docstring); the optimal one of the lowest objective, or a failed one."""
        rows, desired, _, _ = self._motion_rows(state, target)
        motion = (np.vstack(rows), np.concatenate(desired)) if rows else None  # copies of the frame buffers
        idx = np.flatnonzero(self.one_sided)
        results, objectives, modes = [], [], []
        for open_set in itertools.product((False, True), repeat=len(idx)):
            engaged = np.ones(len(self.one_sided), dtype=bool)
            engaged[idx] = ~np.array(open_set, dtype=bool)
            lin = self._linearize(ev, engaged)
            box, position_error, orientation_error = self.build_problem(state, target, lin)
            problem = InequalityQP(box.P, box.q, lower, upper, *self._rows(ev, lin, engaged))
            solution = self._inequality_solver.solve(problem)
            x = solution.x
            results.append((problem, solution, lin, position_error, orientation_error))
            modes.append(engaged)
            objectives.append(float(0.5 * x @ problem.P @ x + problem.q @ x) + self._mode_constant(lin, target, motion)
                              if solution.found else np.inf)
        best = int(np.argmin(objectives))  # the all-engaged mode's failure if none is optimal
        if np.isfinite(objectives[best]):
            self._engaged = modes[best]
        return results[best]

    def compute(self, state: JawState, target: StepTarget) -> ControlResult:
        """Excitations and activations for the step from ``state`` towards ``target``.

        See :meth:`TrackingController.compute`; the QP is the module docstring's.

        Raises
        ------
        SolverError
            A contact mode's QP failed (infeasible included) and ``failure_policy`` is ``'raise'``.
        """
        start = self._start_step(state, target)
        ev = self._predictor.evaluate()
        lower, upper = self._box()
        problem: BoxQP
        if self._contacts:
            problem, solution, lin, position_error, orientation_error = self._solve_modes(
                state, target, ev, lower, upper)
        else:
            lin = self._linearize(ev, self._engaged)
            box, position_error, orientation_error = self.build_problem(state, target, lin)
            problem = BoxQP(box.P, box.q, lower, upper)
            solution = self._solver.solve(problem, warm_start=self._last_x)
        activations, held = self._accept(state, solution, lower, upper)
        self._excitations = (activations if self.dynamics is None else
                             self.dynamics.excitation(self._previous, activations, self.h_s).clip(self.lower,
                                                                                                 self.upper))
        return self._result(start, target, lin, problem, solution, activations, held, position_error,
                            orientation_error)
