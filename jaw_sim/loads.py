"""External point loads on the jaw: a force of fixed world (skull-frame) direction at a body point.

A load ``f`` (N, world frame, held constant over a step, as ArtiSynth's ``PointForce`` or a
marker's ``externalForce``) at body point P (lever arm ``rho = R (P_body - c_body)``) adds the
wrench ``(f, rho x f)`` about the centre of mass. It does not depend on velocity; its pose
Jacobian (:mod:`jaw_sim.evaluation` conventions, ``R -> exp([dtheta]x) R``) has only the
rotation block ``d(rho x f)/dtheta = [f]x [rho]x``, which the semi-implicit step takes
implicitly like the other positional forces (``M^ -= h^2 K``).
"""
from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from jaw_sim.errors import SimulationError
from jaw_sim.state import JawState

Array = NDArray[np.float64]


class PointLoad(NamedTuple):
    """A force ``force_N`` (world frame, N) at the body point ``body_point_m`` (body coordinates, m)."""

    body_point_m: Array
    force_N: Array


def _skew(v: Array) -> Array:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def load_wrench(state: JawState, com_body_m: Array, loads: Sequence[PointLoad]) -> tuple[Array, Array]:
    """Wrench about the centre of mass (6,) (N, N m) and its pose Jacobian ``K`` (6, 6) of ``loads``.

    Raises
    ------
    SimulationError
        A load whose point or force is not a finite 3-vector.
    """
    wrench = np.zeros(6)
    K = np.zeros((6, 6))
    for i, load in enumerate(loads):
        point = np.asarray(load.body_point_m, dtype=float)
        force = np.asarray(load.force_N, dtype=float)
        if point.shape != (3,) or force.shape != (3,) or not (np.isfinite(point).all() and np.isfinite(force).all()):
            raise SimulationError(f'loads[{i}]: body_point_m and force_N must be finite 3-vectors')
        rho = state.R @ (point - com_body_m)
        f_x, rho_x = _skew(force), _skew(rho)
        wrench[:3] += force
        wrench[3:] += rho_x @ force  # rho x f (np.cross costs ~100 µs more per step)
        K[3:, 3:] += f_x @ rho_x
    return wrench, K
