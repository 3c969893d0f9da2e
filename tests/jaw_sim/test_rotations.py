"""jaw_sim.rotations: rotation vectors, matrices and quaternions round-trip."""
from __future__ import annotations

import numpy as np

from jaw_sim.rotations import (
    exp_so3,
    log_so3,
    matrix_from_quaternion_xyzw,
    quaternion_xyzw,
)


def test_rotations_round_trip():
    from scipy.spatial.transform import Rotation
    rng = np.random.default_rng(0)
    for magnitude in (1e-9, 1e-3, 0.3, 2.0, np.pi - 1e-3):
        w = rng.normal(size=3)
        w *= magnitude / np.linalg.norm(w)
        R = exp_so3(w)
        np.testing.assert_allclose(R, Rotation.from_rotvec(w).as_matrix(), atol=1e-14)
        np.testing.assert_allclose(log_so3(R), w, atol=1e-10)
        q = quaternion_xyzw(R)
        q_ref = Rotation.from_matrix(R).as_quat()
        np.testing.assert_allclose(q, q_ref if q_ref[3] >= 0 else -q_ref, atol=1e-14)
        np.testing.assert_allclose(matrix_from_quaternion_xyzw(3.0 * q), R, atol=1e-14)
