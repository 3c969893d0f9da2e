"""Small SO(3) helpers (Rodrigues exp/log, skew matrices, quaternions).

They run in the 1 kHz control and messaging loops, where ``scipy.spatial.transform`` costs
~50-100 µs a call on this machine; they are compiled in :mod:`jaw_sim.kernels` (~1 µs) and
checked against scipy in the tests.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from jaw_sim import so3_kernels

Array = NDArray[np.float64]


def skew(w: Array) -> Array:
    """Return the 3x3 cross-product matrix ``[w]x`` with ``skew(w) @ u == cross(w, u)``."""
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def exp_so3(w: Array) -> Array:
    """Rotation matrix of the rotation vector ``w`` (rad), Rodrigues' formula."""
    return so3_kernels.exp_so3(np.asarray(w, dtype=float))


def log_so3(r: Array) -> Array:
    """Rotation vector (rad) of the rotation matrix ``r``; accurate near 0 and near pi."""
    return so3_kernels.log_so3(np.ascontiguousarray(r, dtype=float))


def quaternion_xyzw(r: Array) -> Array:
    """Unit quaternion (x, y, z, w) of a rotation matrix, w >= 0."""
    return so3_kernels.quaternion_from_matrix(np.ascontiguousarray(r, dtype=float))


def matrix_from_quaternion_xyzw(q: Array) -> Array:
    """Rotation matrix of a quaternion (x, y, z, w); the quaternion need not be normalised."""
    return so3_kernels.matrix_from_quaternion(np.asarray(q, dtype=float))


def through_quaternion(r: Array) -> Array:
    """``r`` as it arrives after crossing a pose message: rebuilt from its unit quaternion.

    Differs from ``r`` by ~1e-16 (it is orthonormalised). The tracking QP is ill-conditioned
    enough to amplify that to ~5e-8 in activations over 100 steps, so the library runner passes
    the controller's inputs through the same rounding as the ROS graph does.
    """
    return so3_kernels.through_quaternion(np.ascontiguousarray(r, dtype=float))
