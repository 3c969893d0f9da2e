"""Evaluation of everything a step needs at one state: forces, Jacobians, constraint rows.

Forces
------
Generalised coordinates: velocity ``u = (v, w)`` (centre-of-mass velocity and angular velocity,
world frame) and pose perturbation ``dx = (dc, dtheta)`` with ``c -> c + dc`` and
``R -> exp([dtheta]x) R``, so that the step's pose update is ``dx = h u``. Forces are wrenches
about the centre of mass, ``(f, tau)`` in N and N m.

Passive forces ``f_p`` (muscle passive tension and damping, scar springs, frame damping, gravity,
gyroscopic torque; the line and scar forces in :mod:`jaw_sim.spring_kernels`) enter the semi-implicit step
with their Jacobians ``K = df_p/dx`` and ``D = df_p/du``; active muscle forces ``A a`` are linear in the
activations ``a`` and explicit.

Every force acting at a body point P (lever arm ``rho = P - c``) with point force ``f(P, vP)``
contributes ``J^T f`` with ``J = [I, -[rho]x]``, and to the Jacobians::

    K += J^T (Xp J + Xv Kv) + [[0, 0], [0, [f]x [rho]x]],   Kv = [0, -[w]x [rho]x]
    D += J^T Xv J
where ``Xp = df/dP`` and ``Xv = df/dvP``.

Constraints
-----------
Each constraint keeps a body point P (lever arm ``rho = P - c``) on the plane of its active
segment (point S, unit normal n): violation ``C = n . (P - S)``, row ``G = [n, rho x n]``.

Drift correction (documented choice): the velocity-level right-hand side asks the step to remove
the whole current violation and the second-order curvature drift of the pose update::

    g = -C / h - (h / 2) n . (w x (w x rho))

so the linearised violation after the step, ``C + h G u + h^2/2 n.(w x (w x rho))``, is zero; the
remaining error is third order in h per step and is corrected again at the next step, so the
violation stays bounded (measured ~2e-9 m over 1 s of free motion at h = 1 ms, ~2e-6 m while
spinning at 40 rad/s; tests/jaw_sim/test_simulator.py).
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from jaw_sim.kernels import prepare_step
from jaw_sim.model import JawModel
from jaw_sim.spring_kernels import SCAR_AXIAL, SCAR_ZERO_REST_LENGTH
from jaw_sim.state import JawState

Array = NDArray[np.float64]


class Evaluation(NamedTuple):
    """Forces, Jacobians and constraint rows at one state (SI units; views of one packed array).

    Attributes
    ----------
    state : JawState
        The state evaluated.
    length_m, rate_m_s : (n_lines,)
        Muscle line lengths and lengthening rates.
    unit_active_N : (n_lines,)
        Active tension per unit activation, ``Fmax FL(l)``.
    passive_tension_N : (n_lines,)
        Passive tension including damping, ``Fmax pf FP(l) + d dl/dt``.
    line_wrench : (6, n_lines)
        Wrench about the centre of mass per unit line tension, ``[e; rho x e]``.
    scar_force_N : (3,)
        Total force of the scar springs on the jaw, N.
    passive_wrench : (6,)
        Total passive wrench ``f_p`` about the centre of mass (N, N m).
    inertia_kg_m2 : (3, 3)
        Inertia about the centre of mass in world axes.
    K, D : (6, 6)
        ``df_p/dx`` and ``df_p/du``.
    M_hat : (6, 6)
        ``M - h D - h^2 K``.
    rhs_free : (6,)
        ``M u + h (f_p - D u)``.
    G : (nc, 6)
        Constraint velocity rows.
    g : (nc,)
        Right-hand side of ``G u = g`` (m/s), with drift correction.
    violation_m : (nc,)
        Signed distance of each constrained point from its active plane, m (positive: allowed side).
    segment : (nc,)
        Index of the active segment of each constraint (as float).
    landmarks_m : (n_points, 3)
        World positions of the model's named body points (``JawModel.point_names``).
    A : (6, n_activations)
        Active wrench per unit activation.
    """

    state: JawState
    length_m: Array
    rate_m_s: Array
    unit_active_N: Array
    passive_tension_N: Array
    line_wrench: Array
    scar_force_N: Array
    passive_wrench: Array
    inertia_kg_m2: Array
    K: Array
    D: Array
    M_hat: Array
    rhs_free: Array
    G: Array
    g: Array
    violation_m: Array
    segment: Array
    landmarks_m: Array
    A: Array


class Evaluator:
    """Packs a :class:`JawModel` for the compiled kernel and unpacks its results."""

    def __init__(self, model: JawModel) -> None:
        self.model = model
        law = model.muscle_law
        points = np.vstack([model.line_jaw_point_m, model.scar_jaw_point_m, np.zeros((1, 3))])
        lines = np.column_stack([model.line_fixed_point_m, law.max_force_N, law.opt_length_m, law.max_length_m,
                                 law.tendon_ratio, law.passive_fraction, law.damping_Ns_per_m])
        scars = np.column_stack([model.scar_anchor_m, model.scar_stiffness_N_per_m, model.scar_damping_Ns_per_m,
                                 model.scar_rest_length_m,
                                 np.where(model.scar_axial, SCAR_AXIAL, SCAR_ZERO_REST_LENGTH)])
        body = np.concatenate([model.inertia_com_kg_m2.ravel(), [model.frame_damping_Ns_per_m,
                               model.frame_damping_Nms_per_rad], model.mass_kg * model.gravity_m_s2])
        cons = model.constraints
        cons_points = np.array([model.body_points_m[c.point_index] for c in cons]).reshape(-1, 3)
        segs = np.vstack([np.zeros((0, 9))] + [np.hstack([c.points_m[:-1], c.points_m[1:] - c.points_m[:-1],
                                                           c.normals]) for c in cons])
        seg_offset = np.cumsum([0] + [len(c.normals) for c in cons]).astype(np.int64)
        nl, nc, nlm = len(lines), len(cons), len(model.body_points_m)
        na = model.n_activations
        sizes = [nl * 10, 3, 6, 9, 36, 36, 36, 6, nc * 6, nc, nc, nc, nlm * 3, 6 * na]
        self._offsets = np.cumsum([0] + sizes).astype(np.int64)
        self._shapes = [(nl, 10), (3,), (6,), (3, 3), (6, 6), (6, 6), (6, 6), (6,), (nc, 6), (nc,), (nc,), (nc,),
                        (nlm, 3), (6, na)]
        self._static = tuple(np.ascontiguousarray(x) for x in (
            points - model.com_body_m, lines, scars, body, cons_points - model.com_body_m,
            segs.reshape(-1, 9), seg_offset, model.body_points_m - model.com_body_m, model.activation_map,
            self._offsets))
        # (slice, shape) of each block; shape None for vectors, which need no reshape
        self._blocks = [(slice(int(self._offsets[i]), int(self._offsets[i + 1])), shape if len(shape) > 1 else None)
                        for i, shape in enumerate(self._shapes)]
        self._mass = model.mass_kg

    def set_line_fixed_points(self, points_m: Array) -> None:
        """Move the fixed (non-jaw) ends of the muscle lines to ``points_m`` (n_lines, 3), world m.

        For a prescribed motion of the bodies the lines attach to (e.g. a recorded hyoid path);
        the rest lengths are unchanged.
        """
        points = np.asarray(points_m, dtype=float)
        lines = self._static[1]
        if points.shape != (lines.shape[0], 3) or not np.isfinite(points).all():
            raise ValueError(f'line fixed points: expected finite shape ({lines.shape[0]}, 3), got {points.shape}')
        lines[:, :3] = points

    def evaluate(self, state: JawState, h_s: float) -> Evaluation:
        """Evaluate forces, Jacobians and constraint rows at ``state`` for a step of ``h_s`` s."""
        s = self._static
        packed = prepare_step(state.R, state.com_m, state.v_m_s, state.omega_rad_s, h_s, self._mass, *s)
        blocks = [packed[sl] if shape is None else packed[sl].reshape(shape) for sl, shape in self._blocks]
        lines = blocks[0]
        return Evaluation(state, lines[:, 0], lines[:, 1], lines[:, 2], lines[:, 3], lines[:, 4:].T, *blocks[1:])
