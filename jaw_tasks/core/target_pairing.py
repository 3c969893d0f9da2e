"""Streamed targets paired with the states they answer, by stamp (the controller node's bookkeeping).

A target stream (the task streamer, or motion capture) publishes pose samples and, for a model
with a bite plane, constraint-force targets, each stamped with the sim time it is for. The
controller node puts what arrives into :class:`StampedTargets` and asks it for the
:class:`~jaw_inverse.targets.StepTarget` of each state; no ROS is involved, so the pairing is tested
with explicit stamps (``tests/jaw_tasks/core/test_target_pairing.py``).

Lock-step: the state at ``t_i`` is answered once the pose samples stamped ``t_i`` and ``t_{i+1}``
(the next stamp held) are there and, when force targets are awaited, the force target stamped
``t_{i+1}``; the frame target is then exactly the library's
(:func:`jaw_inverse.targets.frame_target_between` over ``h``), and everything older than ``t_{i+1}``
is dropped. Arrival order does not matter. Real time: the latest pose, with the velocity of the two
latest samples (their stamps give ``dt``), and the latest force target.
"""
from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

from jaw_inverse.errors import TargetError
from jaw_inverse.targets import StepTarget, frame_target_between

__all__ = ['StampedTargets']

Pose = tuple[NDArray[np.float64], NDArray[np.float64]]


class StampedTargets:
    """Pose and force targets by stamp (ns), paired with states (see the module doc).

    Parameters
    ----------
    h_s : float
        Time step, s (lock-step: the ``dt`` of the frame target's finite difference).
    lock_step : bool
        Pair by stamp (True) or use the latest targets (False).
    awaits_forces : bool
        Lock-step: wait for a force target each step (the model has a bite plane to apply it to);
        without it a force target is refused (:meth:`add_forces`).
    """

    def __init__(self, h_s: float, *, lock_step: bool, awaits_forces: bool) -> None:
        self.h_s = h_s
        self.lock_step = lock_step
        self.awaits_forces = awaits_forces
        self._poses: dict[int, Pose] = {}
        self._forces: dict[int, dict[str, float]] = {}

    def add_pose(self, t_ns: int, R: NDArray[np.float64], p_m: NDArray[np.float64]) -> None:
        """Keep the pose sample stamped ``t_ns`` (real time: only the two latest are kept)."""
        self._poses[t_ns] = R, p_m
        if not self.lock_step and len(self._poses) > 2:
            del self._poses[min(self._poses)]

    def add_forces(self, t_ns: int, forces_N: Mapping[str, float]) -> None:
        """Keep the force target stamped ``t_ns``, N per constraint (real time: only the latest).

        Raises
        ------
        TargetError
            Lock-step without awaited force targets: the model has no bite plane to apply it to.
        """
        if self.lock_step and not self.awaits_forces:
            raise TargetError(f'force target for {sorted(forces_N)} at t = {t_ns * 1e-9:.6f} s, but the model has no '
                              'bite plane (model.bite_planes) to apply it to; the lock-step controller does not use it')
        if not self.lock_step:
            self._forces.clear()
        self._forces[t_ns] = dict(forces_N)

    def target_for(self, t_ns: int) -> StepTarget | None:
        """The step target for the state at ``t_ns``, or None while its targets are incomplete."""
        if not self.lock_step:
            return self._latest()
        later = [t for t in self._poses if t > t_ns]
        if t_ns not in self._poses or not later:
            return None
        t_next = min(later)
        if self.awaits_forces and t_next not in self._forces:
            return None
        (R0, p0), (R1, p1) = self._poses[t_ns], self._poses[t_next]
        target = StepTarget(frame=frame_target_between(R0, p0, R1, p1, self.h_s),
                            constraint_forces_N=self._forces.get(t_next, {}))
        for store in (self._poses, self._forces):
            for t in [t for t in store if t < t_next]:
                del store[t]
        return target

    def _latest(self) -> StepTarget | None:
        """Real time: the latest pose with the velocity of the two latest samples, the latest forces."""
        if not self._poses:
            return None
        samples = sorted(self._poses.items())
        (t0, (R0, p0)), (t1, (R1, p1)) = samples[0], samples[-1]
        frame = frame_target_between(R0, p0, R1, p1, (t1 - t0) * 1e-9 if t1 > t0 else 1.0)
        forces = next(iter(self._forces.values()), {})
        return StepTarget(frame=frame._replace(R=R1, p_m=p1), constraint_forces_N=forces)
