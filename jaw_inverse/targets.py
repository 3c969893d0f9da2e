"""Per-step targets of the tracking controller: a 6-DOF frame, body points, constraint forces.

A target for the step from ``t_i`` to ``t_i + h`` holds the target position at ``t_i`` and the
target velocity over the step. With the target velocity taken as the finite difference of the
target trajectory over the step and the chase time equal to the step (the defaults),
the controller's desired velocity ``v* = v_t + (x_t - x) / T`` is exactly the paper's
``(x_t(t_i + h) - x(t_i)) / h`` (its "target velocities computed online with finite-differencing").
All positions in the skull (world) frame, metres; velocities m/s and rad/s in world axes.
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from jaw_inverse.errors import TargetError
from jaw_inverse.kernels import frame_check
from jaw_sim.rotations import log_so3

Array = NDArray[np.float64]
_FLOAT = np.dtype(np.float64)


class FrameTarget(NamedTuple):
    """Target pose of the jaw body frame at ``t_i`` and its velocity over the step.

    Attributes
    ----------
    R : (3, 3)
        Target orientation (``x_world = R x_body + p``).
    p_m : (3,)
        Target world position of the body-frame origin, m.
    v_m_s : (3,)
        Target velocity of the body-frame origin, m/s.
    omega_rad_s : (3,)
        Target angular velocity (world axes), rad/s.
    """

    R: Array
    p_m: Array
    v_m_s: Array
    omega_rad_s: Array


def frame_target_between(R0: Array, p0_m: Array, R1: Array, p1_m: Array, dt_s: float) -> FrameTarget:
    """Frame target from two pose samples: the pose at ``t0`` and the finite-difference velocity to ``t0 + dt_s``.

    ``v = (p1 - p0) / dt``, ``omega = log(R1 R0^T) / dt`` (world axes). The one place this formula
    lives: trajectories (:meth:`jaw_tasks.core.trajectories.PoseTrajectory.frame_target`) and the ROS
    controller node (streamed samples) both call it.

    Parameters
    ----------
    R0, p0_m : (3, 3), (3,)
        Target pose at ``t0`` (``x_world = R x_body + p``), m.
    R1, p1_m : (3, 3), (3,)
        Target pose at ``t0 + dt_s``.
    dt_s : float
        Time between the samples, s (> 0).
    """
    return FrameTarget(R0, p0_m, (p1_m - p0_m) / dt_s, log_so3(R1 @ R0.T) / dt_s)


class PointTarget(NamedTuple):
    """Target of one body point: position at ``t_i`` (m), velocity (m/s), relative weight."""

    body_point_m: Array
    position_m: Array
    velocity_m_s: Array
    weight: float = 1.0


@dataclass(frozen=True)
class StepTarget:
    """Everything the controller tracks during one step.

    Parameters
    ----------
    frame : FrameTarget, optional
        6-DOF target of the jaw frame.
    points : sequence of PointTarget
        Point targets (one point: partly unconstrained motion; several: weighted fit).
    constraint_forces_N : mapping of str to float
        Target force (N, positive in compression) per named constraint, e.g. ``{'RBITE': 50.0}``.
    frame_point_m : (3,), optional
        Body point (body frame, m) at which the frame target's translation is measured: its
        target position is ``R_t b + p_t`` and velocity ``v_t + omega_t x R_t b``. None: the
        body-frame origin (which lies far from the joint). The position error reported is this point's.
    rotation_weight_m : float, optional
        Weight of the frame's rotation rows against its translation rows, m/rad: an orientation
        error of 1 rad counts like a translation error of ``rotation_weight_m`` metres (a rotation
        ``theta`` about the condyle moves the incisor by ~0.1 m x ``theta``). None: the preset's
        ratio (``paper``: 1e-3 m/rad, i.e. rad/s against mm/s; ``normalized``: 1 m/rad).
    """

    frame: FrameTarget | None = None
    points: Sequence[PointTarget] = ()
    constraint_forces_N: Mapping[str, float] = field(default_factory=dict)
    frame_point_m: Array | None = None
    rotation_weight_m: float | None = None


def _finite(name: str, value: Array, shape: tuple[int, ...]) -> Array:
    arr = np.asarray(value, dtype=float)
    if arr.shape != shape:
        raise TargetError(f'{name}: expected shape {shape}, got {arr.shape}')
    if not np.isfinite(arr).all():
        raise TargetError(f'{name}: must be finite, got {arr.tolist()}')
    return arr


def check_target(target: StepTarget, constraint_names: Sequence[str], *, max_displacement_m: float,
                 max_force_N: float, reference_point_m: Array) -> None:
    """Refuse a malformed, non-finite, out-of-range or unknown-named target.

    Parameters
    ----------
    target : StepTarget
        The target to check.
    constraint_names : sequence of str
        Constraints of the controller's model.
    max_displacement_m : float
        Largest allowed distance (m) of the targeted reference point (frame targets) or of a
        targeted point from where that point is at the intercuspal position.
    max_force_N : float
        Largest allowed magnitude of a constraint-force target, N.
    reference_point_m : (3,)
        Body point whose displacement limits frame targets (the lower incisor).

    Raises
    ------
    TargetError
        With the offending field named and the allowed range.
    """
    if target.frame is None and not target.points and not target.constraint_forces_N:
        raise TargetError('target: empty; give a frame, points or constraint forces')
    if target.frame is not None:
        _check_frame(target.frame, max_displacement_m, reference_point_m)
    if target.frame_point_m is not None:
        _finite('frame_point_m', target.frame_point_m, (3,))
    if target.rotation_weight_m is not None and not (math.isfinite(target.rotation_weight_m)
                                                      and target.rotation_weight_m > 0):
        raise TargetError(f'rotation_weight_m: {target.rotation_weight_m!r} is out of range; allowed (0, inf) m/rad')
    for i, point in enumerate(target.points):
        body = _finite(f'points[{i}].body_point_m', point.body_point_m, (3,))
        position = _finite(f'points[{i}].position_m', point.position_m, (3,))
        _finite(f'points[{i}].velocity_m_s', point.velocity_m_s, (3,))
        if not np.isfinite(point.weight) or point.weight <= 0:
            raise TargetError(f'points[{i}].weight: {point.weight!r} is out of range; allowed (0, inf)')
        if np.linalg.norm(position - body) > max_displacement_m:
            raise TargetError(f'points[{i}].position_m: {np.linalg.norm(position - body) * 1e3:.1f} mm from its '
                              f'intercuspal position; allowed at most {max_displacement_m * 1e3:.1f} mm (unreachable)')
    for name, force in target.constraint_forces_N.items():
        if name not in constraint_names:
            raise TargetError(
                f'constraint_forces_N: unknown constraint {name!r}; the model has {list(constraint_names)}')
        if not math.isfinite(force) or abs(force) > max_force_N:
            raise TargetError(f'constraint_forces_N[{name}]: {force!r} N is out of range; '
                              f'allowed [-{max_force_N:g}, {max_force_N:g}] N')


_FRAME_FIELDS = (('frame.R', (3, 3)), ('frame.p_m', (3,)), ('frame.v_m_s', (3,)), ('frame.omega_rad_s', (3,)))


def _frame_arrays(frame: FrameTarget) -> tuple[Array, ...]:
    """The frame's fields as float64 arrays; raises TargetError for the first malformed or non-finite one."""
    return tuple(np.ascontiguousarray(_finite(name, value, shape))
                 for value, (name, shape) in zip(frame, _FRAME_FIELDS))


def _check_frame(frame: FrameTarget, max_displacement_m: float, reference_point_m: Array) -> None:
    """Frame checks; the common case (float64 arrays of the right shapes) costs one compiled call."""
    fields = tuple(frame)
    for value, (_, shape) in zip(fields, _FRAME_FIELDS):
        if not (type(value) is np.ndarray and value.shape == shape and value.dtype == _FLOAT
                and value.flags.c_contiguous):
            fields = _frame_arrays(frame)  # raises with the details (or accepts an array-like)
            break
    finite, orthonormality, det, moved = frame_check(*fields, np.ascontiguousarray(reference_point_m, dtype=float))
    if not finite:
        _frame_arrays(frame)  # raises naming the first non-finite field
    if orthonormality > 1e-6 or det < 0:
        raise TargetError('frame.R: not a rotation matrix (R^T R = I, det R = +1 within 1e-6)')
    if moved > max_displacement_m:
        raise TargetError(f'frame: target moves the incisor {moved * 1e3:.1f} mm from the '
                          f'intercuspal position; allowed at most {max_displacement_m * 1e3:.1f} mm (unreachable)')
