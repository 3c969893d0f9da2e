"""Compiled (numba) assembly of the tracking QP: frame-target rows and least-squares terms.

Called once or twice per control step; the numpy version of the same algebra costs ~40 µs of
per-call overhead on this machine, these ~3 µs (``bench/bench_inverse.py``).
"""
from __future__ import annotations

import math

import numba
import numpy as np

from jaw_sim.kernels import log_so3

_jit = numba.njit(cache=True, nogil=True, error_model='numpy')


@_jit
def frame_rows(R, com, com_body, R_t, p_t, v_t, omega_t, chase_time, scale):
    """Scaled rows ``J`` (6 x 6) and desired velocity ``v*`` of a 6-DOF frame target.

    ``J u`` is the body-origin velocity and the angular velocity for ``u = (v_com, omega)``;
    ``v* = v_t + e / T`` with the position error of the origin and ``log(R_t R^T)``. Returns
    ``J, v*, |position error|, |orientation error|``.
    """
    origin = com - R @ com_body
    lever = origin - com
    J = np.eye(6)
    J[0, 4], J[0, 5] = lever[2], -lever[1]
    J[1, 3], J[1, 5] = -lever[2], lever[0]
    J[2, 3], J[2, 4] = lever[1], -lever[0]
    e_p = p_t - origin
    e_r = log_so3(R_t @ R.T)
    v_star = np.empty(6)
    for i in range(3):
        v_star[i] = v_t[i] + e_p[i] / chase_time
        v_star[i + 3] = omega_t[i] + e_r[i] / chase_time
    for i in range(6):
        v_star[i] *= scale[i]
        for j in range(6):
            J[i, j] *= scale[i]
    return J, v_star, math.sqrt(e_p @ e_p), math.sqrt(e_r @ e_r)


@_jit
def add_least_squares(P, q, H, b, weight, normalize):
    """``P += w H^T H``, ``q -= w H^T b`` in place; with ``normalize`` H and b are divided by ||H||_F."""
    if normalize:
        norm = math.sqrt(np.sum(H * H))
        if norm > 0.0:
            weight = weight / (norm * norm)
    P += weight * (H.T @ H)
    q -= weight * (H.T @ b)
