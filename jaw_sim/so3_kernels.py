"""Compiled (numba) 3x3 and rotation helpers shared by the step kernels and the controller's kernels.

``skew_to``, ``mm_to`` and ``cross_to`` write into preallocated outputs and are inlined at their call
sites; the rotation functions (exp and log of SO(3), quaternions) are the compiled forms behind
:mod:`jaw_sim.rotations`.
"""
from __future__ import annotations

import math

import numba
import numpy as np

from jaw_sim.numba_cache import use_kernel_cache

use_kernel_cache()  # before the first kernel: the cache folder is keyed on every kernel's source

#: Compiled once, cached on disk (:mod:`jaw_sim.numba_cache`), GIL released; NaN and division by zero follow
#: numpy, not Python.
jit = numba.njit(cache=True, nogil=True, error_model='numpy')
#: For the 3x3 helpers: inlined at their call sites (numba IR). Measured: prepare_step ~11 -> ~8 µs,
#: same results bit for bit, ~1.5 s more to compile (inlining its larger parts as well: ~6.5 µs, +10 s).
jit_inline = numba.njit(cache=True, nogil=True, error_model='numpy', inline='always')

@jit_inline
def skew_to(w, out):
    """``out = [w]x``, the cross-product matrix of ``w``."""
    out[0, 0] = 0.0
    out[0, 1] = -w[2]
    out[0, 2] = w[1]
    out[1, 0] = w[2]
    out[1, 1] = 0.0
    out[1, 2] = -w[0]
    out[2, 0] = -w[1]
    out[2, 1] = w[0]
    out[2, 2] = 0.0


@jit_inline
def mm_to(a, b, out):
    """``out = a @ b`` for 3x3 matrices, without allocating."""
    for i in range(3):
        for j in range(3):
            out[i, j] = a[i, 0] * b[0, j] + a[i, 1] * b[1, j] + a[i, 2] * b[2, j]


@jit_inline
def cross_to(a, b, out):
    """``out = a x b`` for 3-vectors, without allocating."""
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@jit
def exp_so3(w):
    """Rotation matrix of the rotation vector ``w`` (rad), Rodrigues' formula."""
    theta2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2]
    k = np.zeros((3, 3))
    skew_to(w, k)
    if theta2 < 1e-16:
        a, b = 1.0, 0.5
    else:
        theta = math.sqrt(theta2)
        a, b = math.sin(theta) / theta, (1.0 - math.cos(theta)) / theta2
    return np.eye(3) + a * k + b * (k @ k)


@jit
def log_so3(r):
    """Rotation vector (rad) of the rotation matrix ``r``, accurate near 0 and near pi."""
    vee = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    c = min(max(0.5 * (r[0, 0] + r[1, 1] + r[2, 2] - 1.0), -1.0), 1.0)
    theta = math.acos(c)
    if theta < 1e-6:
        return 0.5 * (1.0 + theta * theta / 6.0) * vee
    if math.pi - theta > 1e-4:
        return (0.5 * theta / math.sin(theta)) * vee
    # Near pi: axis from the symmetric part, (R + R^T) / 2 - c I = (1 - c) u u^T; sign from the skew part.
    k = 0
    for i in range(1, 3):
        if r[i, i] > r[k, k]:
            k = i
    u = np.zeros(3)
    for i in range(3):
        u[i] = 0.5 * (r[i, k] + r[k, i]) - (c if i == k else 0.0)
    u /= math.sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2])
    if u[0] * vee[0] + u[1] * vee[1] + u[2] * vee[2] < 0.0:
        u = -u
    return theta * u


@jit
def quaternion_from_matrix(r):
    """Unit quaternion (x, y, z, w), w >= 0, of a rotation matrix (Shepperd's method)."""
    tr = r[0, 0] + r[1, 1] + r[2, 2]
    q = np.empty(4)
    if tr >= max(r[0, 0], r[1, 1], r[2, 2]):
        s = 2.0 * math.sqrt(1.0 + tr)
        q[3], q[0], q[1], q[2] = 0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s
    elif r[0, 0] >= r[1, 1] and r[0, 0] >= r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
        q[3], q[0], q[1], q[2] = (r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s
    elif r[1, 1] >= r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2])
        q[3], q[0], q[1], q[2] = (r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s
    else:
        s = 2.0 * math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1])
        q[3], q[0], q[1], q[2] = (r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s
    q /= math.sqrt(q @ q)
    if q[3] < 0.0:
        q = -q
    return q


@jit
def matrix_from_quaternion(q):
    """Rotation matrix of a quaternion (x, y, z, w); normalised first."""
    x, y, z, w = q / math.sqrt(q @ q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


@jit
def through_quaternion(r):
    """``matrix_from_quaternion(quaternion_from_matrix(r))`` in one call."""
    return matrix_from_quaternion(quaternion_from_matrix(r))
