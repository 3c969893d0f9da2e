"""The targets of a task's steps, sampled in one compiled call (for ``kernel='compiled'``).

:func:`sample_task_targets` computes, for steps ``0 .. n - 1`` from ``t0`` (times advancing as
the simulator's, ``t + h``), what :meth:`jaw_tasks.core.tasks.Task.target` gives for a task with
a :class:`~jaw_tasks.core.trajectories.PoseTrajectory`: the quintic pose at ``t`` and ``t + h``
(:meth:`~jaw_tasks.core.trajectories.PoseTrajectory.pose_at`), both through a quaternion, their
finite-difference velocity (:func:`jaw_inverse.targets.frame_target_between`), and the quintic
bite-force ramp at ``t + h``; plus the rows' target columns (quaternion, incisor). It is the same
arithmetic as those Python functions with the same compiled SO(3) kernels, and gives the same
targets bit for bit for every task of :data:`~jaw_tasks.core.tasks.TASKS`
(``tests/jaw_tasks/core/test_target_kernel.py``). ``quintic`` uses ``math.pow(tau, 3.0)``, the C
``pow`` that Python's ``tau ** 3`` calls (numba's ``** 3`` multiplies, which can differ by an ulp).

Measured (``bench/bench_step.py``, shared loaded machine): ~2.5 µs per step against 100-160 µs for
``Task.target`` called from Python per step.
"""
from __future__ import annotations

import math

from jaw_sim.so3_kernels import exp_so3, jit, log_so3, quaternion_from_matrix, through_quaternion

# Kernels (@jit) are typed by numba from their arguments at compile time, as in jaw_sim.kernels: their
# signatures carry `type: ignore[no-untyped-def]`; jaw_tasks.core.compiled_loop carries the annotated API.


@jit
def quintic_kernel(tau):  # type: ignore[no-untyped-def]
    """:func:`jaw_tasks.core.trajectories.quintic`: ``s(tau)`` for ``tau`` clamped to [0, 1]."""
    tau = min(max(tau, 0.0), 1.0)
    return math.pow(tau, 3.0) * (10.0 - 15.0 * tau + 6.0 * tau * tau)


@jit
def pose_kernel(t, duration, rotation, R_start, p_start, p_end):  # type: ignore[no-untyped-def]
    """:meth:`~jaw_tasks.core.trajectories.PoseTrajectory.pose_at`: ``(R, p)`` at ``t`` s."""
    s = quintic_kernel(t / duration) if duration > 0 else 1.0
    return exp_so3(s * rotation) @ R_start, p_start + s * (p_end - p_start)


@jit
def sample_task_targets(t0, h, duration, rotation, R_start, p_start, p_end, ramp, force, reference_point,  # type: ignore[no-untyped-def]
                        times, R_t, p_t, v_t, w_t, force_N, quaternion, reference_m):
    """Fill the per-step target arrays (one row per step, ``times.shape[0]`` steps) in place.

    ``rotation`` is the trajectory's ``log(R_end R_start^T)``; ``ramp`` (s) and ``force`` (N) the
    bite-force ramp (``force`` 0: no force target). ``reference_m`` receives ``R_t r + p_t`` of the
    body point ``reference_point`` (the incisor: the rows' ``target_incisor_m``).
    """
    t = t0
    for i in range(times.shape[0]):
        times[i] = t
        R0, p0 = pose_kernel(t, duration, rotation, R_start, p_start, p_end)
        R1, p1 = pose_kernel(t + h, duration, rotation, R_start, p_start, p_end)
        R0 = through_quaternion(R0)
        R1 = through_quaternion(R1)
        R_t[i] = R0
        p_t[i] = p0
        v_t[i] = (p1 - p0) / h
        w_t[i] = log_so3(R1 @ R0.T) / h
        if force > 0:
            force_N[i] = force * (quintic_kernel((t + h) / ramp) if ramp > 0 else 1.0)
        quaternion[i] = quaternion_from_matrix(R0)
        reference_m[i] = R0 @ reference_point + p0
        t = t + h
