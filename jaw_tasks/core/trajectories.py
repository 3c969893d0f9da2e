"""Target trajectories between postures: quintic in time, full 6-DOF.

Position moves along the straight line with the quintic profile
``s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5`` (zero velocity and acceleration at both ends);
orientation moves along the geodesic ``R(t) = exp(s log(R1 R0^T)) R0`` with the same profile.
:class:`ChainedTrajectory` runs such legs one after the other (a hinge opening, then a translation).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from jaw_inverse.targets import FrameTarget, frame_target_between
from jaw_sim.rotations import exp_so3, log_so3, through_quaternion
from jaw_tasks.core.postures import Posture

Array = NDArray[np.float64]


def quintic(tau: float) -> float:
    """Quintic blend ``s(tau)`` for ``tau`` in [0, 1] (clamped outside)."""
    tau = min(max(tau, 0.0), 1.0)
    return tau ** 3 * (10.0 - 15.0 * tau + 6.0 * tau * tau)


@dataclass(frozen=True)
class PoseTrajectory:
    """Quintic 6-DOF trajectory of the jaw frame from ``start`` to ``end`` over ``duration_s``.

    A trajectory with ``start == end`` holds a constant pose (clenching).
    """

    start: Posture
    end: Posture
    duration_s: float

    def __post_init__(self) -> None:
        object.__setattr__(self, '_rotation', log_so3(self.end.R @ self.start.R.T))

    def pose_at(self, t_s: float) -> tuple[Array, Array]:
        """Target pose ``(R, p_m)`` at time ``t_s`` (held after the end)."""
        s = quintic(t_s / self.duration_s) if self.duration_s > 0 else 1.0
        R = exp_so3(s * self._rotation) @ self.start.R  # type: ignore[attr-defined]
        return R, self.start.p_m + s * (self.end.p_m - self.start.p_m)

    def frame_target(self, t_s: float, h_s: float) -> FrameTarget:
        """Pose at ``t_s`` and its finite-difference velocity over ``[t_s, t_s + h_s]``.

        The rotations are taken as streamed (``/jaw/target_pose`` carries unit quaternions,
        :func:`jaw_sim.rotations.through_quaternion`), so the library and the ROS graph give the
        controller bit-identical targets.
        """
        return _frame_target(self, t_s, h_s)


@dataclass(frozen=True)
class ChainedTrajectory:
    """Quintic legs one after the other, each at rest at its ends (the pose held after the last).

    Parameters
    ----------
    legs : tuple of PoseTrajectory
        Each leg starts at the posture the previous one ends at.
    """

    legs: tuple[PoseTrajectory, ...]

    @property
    def duration_s(self) -> float:
        """Sum of the legs' durations, s."""
        return sum(leg.duration_s for leg in self.legs)

    def pose_at(self, t_s: float) -> tuple[Array, Array]:
        """Target pose ``(R, p_m)`` at time ``t_s``: the pose of the leg running at ``t_s``."""
        for leg in self.legs[:-1]:
            if t_s < leg.duration_s:
                return leg.pose_at(t_s)
            t_s -= leg.duration_s
        return self.legs[-1].pose_at(t_s)

    def frame_target(self, t_s: float, h_s: float) -> FrameTarget:
        """As :meth:`PoseTrajectory.frame_target`."""
        return _frame_target(self, t_s, h_s)


def _frame_target(trajectory: PoseTrajectory | ChainedTrajectory, t_s: float, h_s: float) -> FrameTarget:
    """Pose of ``trajectory`` at ``t_s`` and its finite-difference velocity over ``[t_s, t_s + h_s]``."""
    R0, p0 = trajectory.pose_at(t_s)
    R1, p1 = trajectory.pose_at(t_s + h_s)
    return frame_target_between(through_quaternion(R0), p0, through_quaternion(R1), p1, h_s)
