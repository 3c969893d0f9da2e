"""The plausibility monitor's per-step values, compiled (numba): one call instead of ~20 numpy calls.

:func:`monitor_values` computes, for a step's target and state, every quantity
:class:`jaw_tasks.core.plausibility.PlausibilityMonitor` compares with its limits, in the order it
checks them (:data:`VALUES`). The formulas are those of the monitor's numpy form (rotation from IP
as the norm of ``log(R R_IP^T)``, the larger condyle displacement from IP, incisor speed as
``v + omega x lever``, the incisor's distance from its target); they agree with it to rounding
(``tests/jaw_tasks/core/test_plausibility_kernels.py``: within 1e-12). Measured in the controller
node (``python -m cProfile bench/bench_graph_callbacks.py --stream --thread-time``): the monitor's check ~220 -> ~36 µs
per step (cProfile).
"""
from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from jaw_sim.so3_kernels import jit, log_so3

Array = NDArray[np.float64]

#: What each entry of :func:`monitor_values` is, as (limit field, of): target first, then state,
#: then the tracking error.
VALUES = (('max_rotation_rad', 'target'), ('max_condyle_shift_m', 'target'), ('max_incisor_speed_m_s', 'target'),
          ('max_angular_speed_rad_s', 'target'), ('max_rotation_rad', 'state'), ('max_condyle_shift_m', 'state'),
          ('max_incisor_speed_m_s', 'state'), ('max_angular_speed_rad_s', 'state'), ('max_tracking_error_m', 'state'))


@jit
def _norm3(x0, x1, x2):  # type: ignore[no-untyped-def]
    return math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)


@jit
def _joint_space(R, p, ip_R, condyles_b, ip_condyles, out, k):  # type: ignore[no-untyped-def]
    """Rotation from IP (rad) into ``out[k]``, the larger condyle displacement from IP (m) into ``out[k + 1]``."""
    w = log_so3(R @ ip_R.T)
    out[k] = _norm3(w[0], w[1], w[2])
    shift = 0.0
    for c in range(condyles_b.shape[0]):
        x = R @ condyles_b[c] + p - ip_condyles[c]
        shift = max(shift, _norm3(x[0], x[1], x[2]))
    out[k + 1] = shift


@jit
def _speeds(v, omega, lever, out, k):  # type: ignore[no-untyped-def]
    """Speed of the point at ``lever`` from the reference (``v + omega x lever``, m/s) and the spin (rad/s)."""
    out[k] = _norm3(v[0] + omega[1] * lever[2] - omega[2] * lever[1], v[1] + omega[2] * lever[0] - omega[0] * lever[2],
                    v[2] + omega[0] * lever[1] - omega[1] * lever[0])
    out[k + 1] = _norm3(omega[0], omega[1], omega[2])


@jit
def monitor_values(target_R, target_p_m, target_v_m_s, target_omega_rad_s, R, com_m, v_m_s, omega_rad_s,  # type: ignore[no-untyped-def]
                   com_b_m, incisor_b_m, ip_R, condyles_b_m, ip_condyles_m):
    """The monitor's values of a step (:data:`VALUES`, SI units), shape (9,).

    Target: pose ``(target_R, target_p_m)`` of the body origin and its velocity (origin, m/s; rad/s);
    state: orientation, centre of mass (m) and its velocity; ``com_b_m``, ``incisor_b_m`` and
    ``condyles_b_m`` (2, 3) in body coordinates, ``ip_condyles_m`` the condyles at IP (world), m.
    """
    out = np.empty(9)
    target_lever = target_R @ incisor_b_m
    _joint_space(target_R, target_p_m, ip_R, condyles_b_m, ip_condyles_m, out, 0)
    _speeds(target_v_m_s, target_omega_rad_s, target_lever, out, 2)
    origin = com_m - R @ com_b_m
    incisor = com_m + R @ (incisor_b_m - com_b_m)
    _joint_space(R, origin, ip_R, condyles_b_m, ip_condyles_m, out, 4)
    _speeds(v_m_s, omega_rad_s, incisor - com_m, out, 6)
    e = target_lever + target_p_m - incisor
    out[8] = _norm3(e[0], e[1], e[2])
    return out
