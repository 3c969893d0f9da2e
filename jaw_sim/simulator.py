"""First-order semi-implicit forward dynamics of the jaw (paper Eqs. 5-8) and its linearisation.

One step from state i solves the KKT system (paper Eq. 6)::

    [ M^ -G^T ] [ u+  ]   [ M u + h f^p + h A a ]        M^ = M - h D - h^2 K
    [ G    0  ] [ lam ] = [ g                   ]        f^p = f_p - D u

for the next velocity ``u+`` and the constraint impulses ``lam`` (N s), then updates the pose on
SE(3): ``c += h v+``, ``R = exp(h [w+]x) R``. Only passive forces are implicit, so ``u+`` and
``lam`` are affine in the activations: ``u+ = u0 + Hu a``, ``lam = lam0 + Hlam a``
(:meth:`Simulator.linearize`: one factorisation, one back-solve for the free term and one per
activation, the paper's section 2.1).
"""
from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from jaw_sim.config import check_range
from jaw_sim.contact import solve_compliant, solve_contact
from jaw_sim.errors import SimulationError
from jaw_sim.evaluation import Evaluation, Evaluator
from jaw_sim.kernels import all_within, integrate, linear_response, solve_kkt_split
from jaw_sim.loads import PointLoad, load_wrench
from jaw_sim.model import JawModel
from jaw_sim.state import JawState

Array = NDArray[np.float64]

#: Activations may exceed [0, 1] by this much (solver round-off) before a step refuses them.
ACTIVATION_TOLERANCE = 1e-9


class Linearization(NamedTuple):
    """Next velocity and constraint impulses as affine functions of the activations.

    ``u+ = u0 + Hu a`` (m/s, rad/s) and ``lam = lam0 + Hlam a`` (N s), valid for the state it was
    computed at and the active constraint set ``active`` (all constraints when bilateral).
    """

    u0: Array
    Hu: Array
    lam0: Array
    Hlam: Array
    h_s: float
    constraint_names: tuple[str, ...]
    active: NDArray[np.bool_]

    def velocity(self, activations: Array) -> Array:
        """Next generalised velocity for ``activations``."""
        return self.u0 + self.Hu @ activations

    def impulses(self, activations: Array) -> Array:
        """Constraint impulses (N s) for ``activations``; inactive constraints give 0."""
        return self.lam0 + self.Hlam @ activations


class StepRecord(NamedTuple):
    """What happened in one step from ``t_s`` to ``t_s + h``; positions are those at ``t_s``.

    All arrays in SI units (m, m/s, rad/s, N). Muscle arrays are per muscle line; constraint
    arrays follow ``Simulator.constraint_names`` (force = impulse / h, positive in compression,
    zero when a unilateral constraint is inactive).
    """

    t_s: float
    R: Array
    p_m: Array
    com_m: Array
    twist: Array
    incisor_m: Array
    condyle_m: Array
    activations: Array
    muscle_length_m: Array
    muscle_rate_m_s: Array
    muscle_active_N: Array
    muscle_passive_N: Array
    constraint_force_N: Array
    constraint_violation_m: Array
    scar_force_N: Array

    @property
    def muscle_tension_N(self) -> Array:
        """Total tension of each muscle line, N."""
        return self.muscle_active_N + self.muscle_passive_N


class Simulator:
    """Steps a :class:`JawModel` with the paper's semi-implicit scheme.

    Parameters
    ----------
    model : JawModel
        The model to simulate.
    h_s : float
        Time step, s, in (0, 0.01].
    state : JawState, optional
        Initial state; defaults to rest at the intercuspal position.
    """

    def __init__(self, model: JawModel, h_s: float = 1e-3, state: JawState | None = None) -> None:
        self.model = model
        self.h_s = check_range('h_s', h_s, 0.0, 0.01, lo_open=True)
        self.evaluator = Evaluator(model)
        self.constraint_names = model.constraint_names
        self.unilateral = np.array([c.unilateral for c in model.constraints], dtype=bool)
        self._any_unilateral = bool(self.unilateral.any())
        self._incisor = model.point_index('lower_incisor')
        self._condyle = model.point_index('right_condyle')
        self._origin = model.point_index('body_origin')
        self._all_free = np.ones(1)
        self._active = ~self.unilateral
        self._compliance = model.config.contact_compliance_per_kg
        self._evaluation: Evaluation | None = None
        self._state = state or JawState.from_pose(np.eye(3), np.zeros(3), model.com_body_m)

    @property
    def state(self) -> JawState:
        """Current state."""
        return self._state

    def reset(self, state: JawState) -> None:
        """Replace the current state (unilateral constraints start inactive)."""
        self._state = state
        self._active = ~self.unilateral
        self._evaluation = None

    def set_line_fixed_points(self, points_m: Array) -> None:
        """Move the non-jaw ends of the muscle lines (n_lines, 3), world m, from the next evaluation on.

        A prescribed motion of the body they attach to (e.g. a recorded hyoid path); see
        :meth:`jaw_sim.evaluation.Evaluator.set_line_fixed_points`.
        """
        self.evaluator.set_line_fixed_points(points_m)
        self._evaluation = None

    def warm_up(self) -> None:
        """Compile the step kernels now (a throwaway copy takes one step; this one is unchanged).

        The first call on a fresh machine compiles for ~10-25 s (cached on disk afterwards).
        """
        copy = Simulator(self.model, self.h_s, self._state)
        copy.linearize()
        copy.step(np.zeros(self.model.n_activations))

    def evaluate(self) -> Evaluation:
        """Forces, Jacobians and constraint rows at the current state (cached until it changes)."""
        if self._evaluation is None or self._evaluation.state is not self._state:
            self._evaluation = self.evaluator.evaluate(self._state, self.h_s)
        return self._evaluation

    def _solve(self, ev: Evaluation, kernel: Callable[..., tuple[Array, Array]], *args: Any,
               M_hat: Array | None = None) -> tuple[Array, Array]:
        """Velocities (6, k) and impulses (nc, k) of the KKT system: ``kernel(M^, G, rhs_free, g, *args)``.

        ``kernel`` is :func:`~jaw_sim.kernels.solve_kkt_split` or
        :func:`~jaw_sim.kernels.linear_response`; ``M_hat`` replaces ``ev.M_hat`` (external loads).
        """
        try:
            return kernel(ev.M_hat if M_hat is None else M_hat, ev.G, ev.rhs_free, ev.g, *args)
        except np.linalg.LinAlgError as err:
            raise SimulationError(f't = {ev.state.t_s:.6f} s: KKT system is singular ({err})') from err

    def linearize(self) -> Linearization:
        """Affine response of the next velocity and impulses to the activations at the current state.

        One factorisation of the KKT matrix, one back-solve for the free term and one per
        activation. With unilateral constraints the active set of the last step is used; the
        response is affine only while that set holds.
        """
        ev = self.evaluate()
        if self._compliance > 0.0:
            k = ev.A.shape[1]
            rhs = np.column_stack([ev.rhs_free, self.h_s * ev.A])
            g = np.column_stack([ev.g, np.zeros((len(ev.g), k))])
            u, lam = solve_compliant(ev.M_hat, ev.G, rhs, g, self._active, self._compliance)
        else:
            u, lam = self._solve(ev, linear_response, ev.A, self.h_s, self._active)
        return Linearization(u[:, 0], u[:, 1:], lam[:, 0], lam[:, 1:], self.h_s,
                             self.constraint_names, self._active.copy())

    def _check_activations(self, activations: Array) -> Array:
        a = np.asarray(activations, dtype=float)
        n = self.model.n_activations
        if a.shape != (n,):
            raise SimulationError(
                f'activations: expected shape ({n},) for {list(self.model.activation_names)}, got {a.shape}')
        if not all_within(np.ascontiguousarray(a), -ACTIVATION_TOLERANCE, 1.0 + ACTIVATION_TOLERANCE):  # NaN fails too
            i = int(np.argmin((a >= -ACTIVATION_TOLERANCE) & (a <= 1.0 + ACTIVATION_TOLERANCE)))
            raise SimulationError(f'activations[{self.model.activation_names[i]}] = {float(a[i])!r} is outside [0, 1]')
        return a

    def _solve_step(self, ev: Evaluation, active_wrench: Array,
                    M_hat: Array | None = None) -> tuple[Array, Array, NDArray[np.bool_]]:
        """Velocity and impulses of the step; resolves the unilateral active set when needed."""
        active = self._active.copy()
        h = self.h_s
        if self._compliance > 0.0:
            return solve_contact(ev.M_hat if M_hat is None else M_hat, ev.G, ev.rhs_free + h * active_wrench, ev.g,
                                 self.unilateral, active, self._compliance, ev.state.t_s)
        impulse = (h * active_wrench)[:, None]
        for _ in range(2 * len(active) + 1):
            u, lam = self._solve(ev, solve_kkt_split, impulse, self._all_free, active, M_hat=M_hat)
            u, lam = u[:, 0], lam[:, 0]
            if not self._any_unilateral:
                return u, lam, active
            predicted = ev.violation_m + h * (ev.G @ u)
            pulling = active & self.unilateral & (lam < 0.0)
            penetrating = ~active & (predicted < 0.0)
            if not pulling.any() and not penetrating.any():
                return u, lam, active
            if pulling.any():
                active[int(np.argmin(np.where(pulling, lam, np.inf)))] = False
            else:
                active[int(np.argmin(np.where(penetrating, predicted, np.inf)))] = True
        raise SimulationError(f't = {ev.state.t_s:.6f} s: unilateral constraint set did not settle')

    def step(self, activations: Array, loads: Sequence[PointLoad] = ()) -> StepRecord:
        """Advance one step with the given activations (one per ``model.activation_names``, in [0, 1]).

        ``loads`` are external point forces (world frame, N) held over the step
        (:mod:`jaw_sim.loads`); they are not part of :meth:`linearize`.

        Returns
        -------
        StepRecord
            The state at the start of the step and the forces applied during it.

        Raises
        ------
        SimulationError
            Activations of the wrong shape, non-finite or outside [0, 1]; a singular KKT system;
            a non-finite state after the step.
        """
        a = self._check_activations(activations)
        ev = self.evaluate()
        state, h = ev.state, self.h_s
        if loads:
            load, K_load = load_wrench(state, self.model.com_body_m, loads)
            u, lam, active = self._solve_step(ev, ev.A @ a + load, ev.M_hat - (h * h) * K_load)
        else:
            u, lam, active = self._solve_step(ev, ev.A @ a)
        if not (math.isfinite(np.dot(u, u)) or np.isfinite(u).all()):  # the dot is the cheap test
            raise SimulationError(f't = {state.t_s:.6f} s: non-finite velocity after the step')
        self._active = active
        landmarks = ev.landmarks_m
        # Positional, in field order (keywords cost ~1 µs more per step).
        record = StepRecord(
            state.t_s, state.R, landmarks[self._origin], state.com_m, state.twist, landmarks[self._incisor],
            landmarks[self._condyle], a, ev.length_m, ev.rate_m_s, (self.model.activation_map @ a) * ev.unit_active_N,
            ev.passive_tension_N, lam / h, ev.violation_m, ev.scar_force_N)
        pose = integrate(state.R, state.com_m, u, h)
        self._state = JawState(pose[:9].reshape(3, 3), pose[9:], u[:3], u[3:], state.t_s + h)
        return record
