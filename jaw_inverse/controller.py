"""The inverse tracking controller: one box QP over activations per step (paper Eqs. 9-11).

At state ``x_i`` the controller's own model gives ``u+ = u0 + Hu a`` and ``lam = lam0 + Hlam a``
(:meth:`jaw_sim.simulator.Simulator.linearize`). Movement targets map the velocity to target
space, ``J u`` (body-origin velocity and angular velocity for a frame, point velocities for
points), and ask for ``v* = v_t + e / T`` (``e``: position error, orientation error
``log(R_t R^T)`` in world axes). The QP::

    min_a  w_m/2 ||S_m (J Hu a - (v* - J u0))||^2 + w_c/2 ||s_c (Hlam_c a - (h xi - lam0_c))||^2
           + w_a/2 a^T W^-1 a + w_l1 sum(a) + w_d/2 ||a - a_prev||^2
    s.t.   lb <= a <= ub

with the unit scales ``S_m``, ``s_c`` of the preset (:mod:`jaw_inverse.settings`).
"""
from __future__ import annotations

import dataclasses
import math
import time
from typing import ClassVar, NamedTuple

import numpy as np
from numpy.typing import NDArray

from jaw_inverse.errors import ControllerConfigError, SolverError
from jaw_inverse.kernels import add_least_squares, frame_rows
from jaw_inverse.qp.problem import BoxQP, Solution
from jaw_inverse.qp.registry import make_solver
from jaw_inverse.settings import PRESET_SCALES, ControllerConfig
from jaw_inverse.targets import FrameTarget, StepTarget, check_target
from jaw_sim.model import JawModel
from jaw_sim.rotations import skew
from jaw_sim.simulator import Linearization, Simulator
from jaw_sim.state import JawState

Array = NDArray[np.float64]


class ControlResult(NamedTuple):
    """Outcome of one controller step.

    Attributes
    ----------
    activations : (n,)
        Activations to apply (the QP solution, or the previous ones if ``held``).
    solution : Solution
        The QP solver's answer (status, iterations, time, multipliers).
    problem : BoxQP
        The QP that was solved (for independent checks).
    held : bool
        The solve failed and ``failure_policy='hold_previous'`` applied the previous activations.
    position_error_m : float
        Distance between the tracked frame origin (or first point) and its target at ``t_i``, m.
    orientation_error_rad : float
        Angle of ``R_t R^T`` at ``t_i`` (frame targets; 0 otherwise), rad.
    predicted_twist : (6,)
        Next velocity the controller's model predicts for ``activations``.
    predicted_forces_N : (nc,)
        Constraint forces the controller's model predicts, N.
    force_error_N : (nc,)
        Predicted minus target force for targeted constraints (0 elsewhere), N.
    compute_time_s : float
        Wall time of the whole step (linearisation, assembly, solve), s.
    """

    activations: Array
    solution: Solution
    problem: BoxQP
    held: bool
    position_error_m: float
    orientation_error_rad: float
    predicted_twist: Array
    predicted_forces_N: Array
    force_error_N: Array
    compute_time_s: float


class TrackingController:
    """Computes activations that track movement and constraint-force targets.

    Parameters
    ----------
    model : JawModel
        The controller's own model (may differ from the simulated patient's).
    h_s : float
        Step of the simulation it drives, s.
    config : ControllerConfig, optional
        Weights, preset, bounds and solver; defaults to the paper's.
    """

    #: Whether this class computes :attr:`ControllerConfig.extensions` (one-sided constraints,
    #: activation dynamics): only :class:`jaw_inverse.extended.ExtendedController` does.
    computes_extensions: ClassVar[bool] = False

    def __init__(self, model: JawModel, h_s: float, config: ControllerConfig | None = None) -> None:
        self.model = model
        self.config = config = config or ControllerConfig()
        if config.extensions and not self.computes_extensions:
            raise ControllerConfigError(
                f'{", ".join(config.extensions)}: {type(self).__name__} solves the paper\'s bilateral QP over '
                f'activations; use jaw_inverse.extended.make_controller (ExtendedController)')
        self.h_s = h_s
        self._predictor = Simulator(model, h_s)
        n = model.n_activations
        self.lower, self.upper = np.zeros(n), np.ones(n)
        for name, (lo, hi) in config.bounds.items():
            if name not in model.activation_names:
                raise ControllerConfigError(
                    f'bounds: unknown muscle {name!r}; the model has {list(model.activation_names)}')
            i = model.activation_names.index(name)
            self.lower[i], self.upper[i] = lo, hi
        inv_w = 1.0 / model.activation_csa_mm2 if config.l2_weights == 'inverse_csa' else np.ones(n)
        if config.preset == 'normalized':
            inv_w = inv_w / inv_w.sum()
        self._l2 = config.w_l2 * np.diag(inv_w) + config.w_damping * np.eye(n)
        self._l1 = config.w_l1 * np.ones(n)
        self._normalize = config.preset == 'normalized'
        self._v_scale, w_scale, self._impulse_scale = PRESET_SCALES[config.preset]
        self._frame_scale = np.array([self._v_scale] * 3 + [w_scale] * 3)
        self._frame_J, self._frame_v_star = np.empty((6, 6)), np.empty(6)  # reused by every step
        self._solver = make_solver(config.solver, n)
        self._incisor_b = model.body_points_m[model.point_index('lower_incisor')]
        self._previous = np.zeros(n)
        self._last_x: Array | None = None
        self._constraint_rows: dict[tuple[tuple[str, ...], tuple[str, ...]], NDArray[np.intp]] = {}

    def warm_up(self) -> None:
        """Compile the numba kernels of a control step now (one throwaway step at IP).

        On a fresh machine the first call compiles for ~10-25 s (cached on disk afterwards); a
        node calls this before it announces itself, so that the first real answer is not late.
        The previous activations and the warm start are kept.
        """
        state = JawState.from_pose(np.eye(3), np.zeros(3), self.model.com_body_m).as_received(self.model.com_body_m)
        frame = FrameTarget(state.R, np.zeros(3), np.zeros(3), np.zeros(3))
        forces = {name: 1.0 for name in self.model.constraint_names if name.endswith('BITE')}
        previous, last_x = self._previous, self._last_x
        self.compute(state, StepTarget(frame=frame, constraint_forces_N=forces))
        self._previous, self._last_x = previous, last_x

    @property
    def previous_activations(self) -> Array:
        """Activations of the last step (zeros before the first)."""
        return self._previous

    def set_chase_time(self, chase_time_s: float) -> None:
        """Change ``chase_time_s`` between steps, s (it sets only the frame rows' desired velocity: no rebuild).

        Raises
        ------
        ControllerConfigError
            ``chase_time_s`` outside the range :class:`~jaw_inverse.settings.ControllerConfig` allows.
        """
        self.config = dataclasses.replace(self.config, chase_time_s=chase_time_s)

    def reset(self, activations: Array | None = None) -> None:
        """Forget the previous step (damping reference and warm start)."""
        self._previous = np.zeros(self.model.n_activations) if activations is None else np.asarray(activations, float)
        self._last_x = None

    def _frame_reading(self, frame: FrameTarget, target: StepTarget) -> tuple[Array, Array, Array, Array]:
        """How the frame rows read ``frame`` (``target.frame``): target position, velocity, COM offset, row scale.

        Position (m) and velocity (m/s) of the point measured, the body-frame offset of the COM from
        it (m) and the rows' scale: at the origin by default; with ``target.frame_point_m`` (b) at
        that point, its offset from the COM in place of the origin's; ``target.rotation_weight_m``
        sets the rotation rows' scale.
        """
        scale, p_t, v_t, measured_com_b = self._frame_scale, frame.p_m, frame.v_m_s, self.model.com_body_m
        if target.frame_point_m is not None:  # rows of the point b: its offset from the COM replaces the origin's
            b = np.asarray(target.frame_point_m, dtype=float)
            lever = frame.R @ b
            p_t, v_t, measured_com_b = p_t + lever, v_t + np.cross(frame.omega_rad_s, lever), measured_com_b - b
        if target.rotation_weight_m is not None:
            scale = np.concatenate([scale[:3], np.full(3, self._v_scale * target.rotation_weight_m)])
        return p_t, v_t, measured_com_b, scale

    def _motion_rows(self, state: JawState, target: StepTarget) -> tuple[list[Array], list[Array], float, float]:
        """Rows J (k x 6) and desired velocities v* (k,), scaled by the preset, per target.

        The frame target's rows are buffers that the next call overwrites.
        """
        com_b = self.model.com_body_m
        T = self.config.chase_time_s or self.h_s
        rows, desired = [], []
        position_error = orientation_error = 0.0
        if target.frame is not None:
            frame = target.frame
            p_t, v_t, measured_com_b, scale = self._frame_reading(frame, target)
            position_error, orientation_error = frame_rows(
                state.R, state.com_m, measured_com_b, frame.R, p_t, v_t, frame.omega_rad_s, T,
                scale, self._frame_J, self._frame_v_star)
            rows.append(self._frame_J)
            desired.append(self._frame_v_star)
        for i, point in enumerate(target.points):
            where = state.point_m(point.body_point_m, com_b)
            J = np.hstack([np.eye(3), -skew(where - state.com_m)])
            e_p = point.position_m - where
            w = np.sqrt(point.weight) * self._v_scale
            rows.append(w * J)
            desired.append(w * (point.velocity_m_s + e_p / T))
            if target.frame is None and i == 0:
                position_error = math.sqrt(e_p @ e_p)
        return rows, desired, position_error, orientation_error

    def build_problem(self, state: JawState, target: StepTarget, lin: Linearization) -> tuple[BoxQP, float, float]:
        """The QP of one step, and the position (m) and orientation (rad) errors at ``state``."""
        cfg = self.config
        rows, desired, position_error, orientation_error = self._motion_rows(state, target)
        P = self._l2.copy()
        q = self._l1 - cfg.w_damping * self._previous
        if rows:
            J = rows[0] if len(rows) == 1 else np.vstack(rows)
            H = J @ lin.Hu
            b = (desired[0] if len(desired) == 1 else np.concatenate(desired)) - J @ lin.u0
            self._add_least_squares(P, q, H, b, cfg.w_motion)
        if target.constraint_forces_N:
            idx = self._rows_of(tuple(target.constraint_forces_N), lin.constraint_names)
            xi = np.array(list(target.constraint_forces_N.values()), dtype=float)
            s = self._impulse_scale
            H = s * lin.Hlam[idx]
            b = s * (self.h_s * xi - lin.lam0[idx])
            self._add_least_squares(P, q, H, b, cfg.w_force)
        return BoxQP(P, q, self.lower, self.upper), position_error, orientation_error

    def _rows_of(self, names: tuple[str, ...], constraint_names: tuple[str, ...]) -> NDArray[np.intp]:
        """Indices of the constraints ``names`` in ``constraint_names`` (cached)."""
        key = (names, constraint_names)
        rows = self._constraint_rows.get(key)
        if rows is None:
            rows = self._constraint_rows[key] = np.array([constraint_names.index(n) for n in names], dtype=np.intp)
        return rows

    def _add_least_squares(self, P: Array, q: Array, H: Array, b: Array, weight: float) -> None:
        add_least_squares(P, q, np.ascontiguousarray(H), b, weight, self._normalize)

    def compute(self, state: JawState, target: StepTarget) -> ControlResult:
        """Activations for the step from ``state`` towards ``target``.

        Raises
        ------
        TargetError
            The target is malformed, non-finite, unreachable or names an unknown constraint.
        SolverError
            The QP failed and ``failure_policy`` is ``'raise'`` (the message gives the status).
        """
        start = self._start_step(state, target)
        lin = self._predictor.linearize()
        problem, position_error, orientation_error = self.build_problem(state, target, lin)
        solution = self._solver.solve(problem, warm_start=self._last_x)
        activations, held = self._accept(state, solution, self.lower, self.upper)
        return self._result(start, target, lin, problem, solution, activations, held, position_error,
                            orientation_error)

    def _start_step(self, state: JawState, target: StepTarget) -> float:
        """Check ``target`` (TargetError if it is bad), put the predictor at ``state``; the start time, s."""
        start = time.perf_counter()
        cfg = self.config
        check_target(target, self.model.constraint_names, max_displacement_m=cfg.max_target_displacement_m,
                     max_force_N=cfg.max_target_force_N, reference_point_m=self._incisor_b)
        self._predictor.reset(state)
        return start

    def _accept(self, state: JawState, solution: Solution, lower: Array, upper: Array) -> tuple[Array, bool]:
        """The step's activations: the solution clipped to ``[lower, upper]``, or by ``failure_policy``.

        Raises
        ------
        SolverError
            The solve failed and ``failure_policy`` is ``'raise'``.
        """
        if not solution.found:
            if self.config.failure_policy == 'raise':
                raise SolverError(f't = {state.t_s:.6f} s: QP solve failed with status {solution.status!r} '
                                  f'({solution.solver}, {solution.iterations} iterations)', solution)
            return self._previous.copy(), True
        self._last_x = solution.x
        return solution.x.clip(lower, upper), False

    def _result(self, start: float, target: StepTarget, lin: Linearization, problem: BoxQP, solution: Solution,
                activations: Array, held: bool, position_error: float, orientation_error: float) -> ControlResult:
        """Remember ``activations`` as the previous ones and report the step (predicted twist and forces)."""
        self._previous = activations
        forces = lin.impulses(activations) / self.h_s
        force_error = np.zeros(forces.shape)
        for name, xi in target.constraint_forces_N.items():
            i = lin.constraint_names.index(name)
            force_error[i] = forces[i] - xi
        return ControlResult(activations, solution, problem, held, position_error, orientation_error,
                             lin.velocity(activations), forces, force_error, time.perf_counter() - start)
