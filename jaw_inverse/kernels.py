"""Compiled (numba) kernels of a control step: frame-target checks and rows, least-squares terms.

Called once or twice per control step; the numpy version of the same algebra costs ~40 µs of
per-call overhead on this machine, these ~3 µs (``bench/bench_inverse.py``).
"""
from __future__ import annotations

import math

import numpy as np

from jaw_sim.so3_kernels import jit, log_so3


@jit
def frame_rows(R, com, com_body, R_t, p_t, v_t, omega_t, chase_time, scale, J, v_star):
    """Scaled rows ``J`` (6 x 6) and desired velocity ``v*`` (6,) of a 6-DOF frame target, into ``J``, ``v_star``.

    ``J u`` is the body-origin velocity and the angular velocity for ``u = (v_com, omega)``;
    ``v* = v_t + e / T`` with the position error of the origin and ``log(R_t R^T)``. Returns
    ``|position error|, |orientation error|``.
    """
    origin = com - R @ com_body
    lever = origin - com
    J[:, :] = 0.0
    for i in range(6):
        J[i, i] = 1.0
    J[0, 4], J[0, 5] = lever[2], -lever[1]
    J[1, 3], J[1, 5] = -lever[2], lever[0]
    J[2, 3], J[2, 4] = lever[1], -lever[0]
    e_p = p_t - origin
    e_r = log_so3(R_t @ R.T)
    for i in range(3):
        v_star[i] = v_t[i] + e_p[i] / chase_time
        v_star[i + 3] = omega_t[i] + e_r[i] / chase_time
    for i in range(6):
        v_star[i] *= scale[i]
        for j in range(6):
            J[i, j] *= scale[i]
    return math.sqrt(e_p @ e_p), math.sqrt(e_r @ e_r)


@jit
def add_least_squares(P, q, H, b, weight, normalize):
    """``P += w H^T H``, ``q -= w H^T b`` in place; with ``normalize`` H and b are divided by ||H||_F."""
    if normalize:
        norm = math.sqrt(np.sum(H * H))
        if norm > 0.0:
            weight = weight / (norm * norm)
    P += weight * (H.T @ H)
    q -= weight * (H.T @ b)


@jit
def frame_check(R, p, v, omega, reference_point):
    """Measures of a frame target that its checks compare with their limits.

    Returns ``finite`` (every entry of the four fields is finite), ``max |R^T R - I|``,
    ``det R`` and the distance ``|R r + p - r|`` that the target moves the reference point
    ``r``. The last three are meaningful only when ``finite``.
    """
    finite = True
    for i in range(3):
        finite &= math.isfinite(p[i]) and math.isfinite(v[i]) and math.isfinite(omega[i])
        for j in range(3):
            finite &= math.isfinite(R[i, j])
    orthonormality = 0.0
    moved = 0.0
    for i in range(3):
        for j in range(3):
            gram = R[0, i] * R[0, j] + R[1, i] * R[1, j] + R[2, i] * R[2, j]
            orthonormality = max(orthonormality, abs(gram - (1.0 if i == j else 0.0)))
        d = R[i, 0] * reference_point[0] + R[i, 1] * reference_point[1] + R[i, 2] * reference_point[2] + p[i] \
            - reference_point[i]
        moved += d * d
    det = (R[0, 0] * (R[1, 1] * R[2, 2] - R[1, 2] * R[2, 1]) - R[0, 1] * (R[1, 0] * R[2, 2] - R[1, 2] * R[2, 0])
           + R[0, 2] * (R[1, 0] * R[2, 1] - R[1, 1] * R[2, 0]))
    return finite, orthonormality, det, math.sqrt(moved)


@jit
def box_qp_valid(P, q, lb, ub, symmetry_rtol):
    """True iff every entry is finite, ``max |P - P^T| <= rtol max |P|`` and ``lb <= ub``.

    Shapes must already match (``P`` n x n, the vectors of length n).
    """
    n = q.shape[0]
    p_max = 0.0
    asym = 0.0
    for i in range(n):
        if not (math.isfinite(q[i]) and math.isfinite(lb[i]) and math.isfinite(ub[i]) and lb[i] <= ub[i]):
            return False
        for j in range(n):
            if not math.isfinite(P[i, j]):
                return False
            p_max = max(p_max, abs(P[i, j]))
            asym = max(asym, abs(P[i, j] - P[j, i]))
    return asym <= symmetry_rtol * p_max
