"""Plausibility monitor: the fragment (or its target) must be where a jaw can be, moving as a jaw can move.

Every QP of a spin-out can report "optimal": the QP only sees one step. The monitor checks, per
step, what the QP cannot: joint-space limits of the target and of the state (rotation from the
intercuspal position, IP, and condyle displacement from IP), the fragment's speed (incisor
speed, angular speed) and the tracking error of the incisor. The defaults lie well beyond what
a human jaw does (opening ~30 deg, incisor speeds < 0.5 m/s) and well below a spin-out (180 deg,
12 m/s).
"""
from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from jaw_inverse.targets import FrameTarget, StepTarget
from jaw_sim.config import check_choice, check_range
from jaw_sim.model import JawModel
from jaw_sim.state import JawState
from jaw_tasks.core.errors import TaskError
from jaw_tasks.core.plausibility_kernels import VALUES, monitor_values

Array = NDArray[np.float64]


class PlausibilityError(TaskError):
    """The monitor stopped a run (``action='stop'``); the message names the limit and the value."""


@dataclass(frozen=True)
class PlausibilityLimits:
    """Limits of the monitor and what to do when one is exceeded.

    Parameters
    ----------
    max_rotation_rad : float
        Largest rotation of the body frame from IP (target or state), rad (0.45 rad = 26 deg; the
        controller refuses targets moving the incisor > 50 mm, ~0.5 rad about the condyle).
    max_condyle_shift_m : float
        Largest displacement of either condyle from IP (target or state), m.
    max_incisor_speed_m_s : float
        Largest incisor speed of the state or the target, m/s.
    max_angular_speed_rad_s : float
        Largest angular speed of the state or the target, rad/s.
    max_tracking_error_m : float
        Largest distance of the incisor from its target, m.
    action : {'stop', 'hold'}
        ``'stop'``: end the run with an error; ``'hold'``: keep the last plausible target until
        the monitor is clear again (each held step is counted).
    """

    max_rotation_rad: float = 0.45
    max_condyle_shift_m: float = 0.02
    max_incisor_speed_m_s: float = 1.0
    max_angular_speed_rad_s: float = 15.0
    max_tracking_error_m: float = 0.01
    action: str = 'stop'

    def __post_init__(self) -> None:
        for name in ('max_rotation_rad', 'max_condyle_shift_m', 'max_incisor_speed_m_s', 'max_angular_speed_rad_s',
                     'max_tracking_error_m'):
            check_range(name, getattr(self, name), 0.0, lo_open=True)
        check_choice('action', self.action, ('stop', 'hold'))


class Violation(NamedTuple):
    """A limit exceeded: which (``limit`` is the :class:`PlausibilityLimits` field), by what, when."""

    limit: str
    value: float
    bound: float
    t_s: float
    of: str  # 'target' or 'state'

    def message(self) -> str:
        """One line naming the limit, the value and the bound."""
        return (f't = {self.t_s:.3f} s: {self.of} exceeds {self.limit} = {self.bound:g} '
                f'({self.value:.4g}); implausible for a jaw')


class PlausibilityMonitor:
    """Checks targets and states against :class:`PlausibilityLimits` (see the module docstring).

    Parameters
    ----------
    model : JawModel
        For the incisor and condyle body points.
    ip_R, ip_p_m : (3, 3), (3,)
        The intercuspal pose of the body frame.
    limits : PlausibilityLimits, optional
    """

    def __init__(self, model: JawModel, ip_R: Array, ip_p_m: Array, limits: PlausibilityLimits | None = None) -> None:
        self.limits = limits or PlausibilityLimits()
        self.model = model
        self._ip_R, self._ip_p = np.asarray(ip_R, dtype=float), np.asarray(ip_p_m, dtype=float)
        self._incisor_b = model.body_points_m[model.point_index('lower_incisor')]
        self._condyles_b = model.body_points_m[[model.point_index('right_condyle'), model.point_index('left_condyle')]]
        self._ip_condyles = self._condyles_b @ self._ip_R.T + self._ip_p
        #: The limit of each of :data:`~jaw_tasks.core.plausibility_kernels.VALUES`.
        self._bounds = np.array([getattr(self.limits, limit) for limit, _ in VALUES])
        at_ip = JawState.from_pose(self._ip_R, self._ip_p, model.com_body_m)
        self.check(at_ip, FrameTarget(self._ip_R, self._ip_p, np.zeros(3), np.zeros(3)))  # compile (cached) now
        #: Violations per limit name.
        self.counts: Counter[str] = Counter()
        self.first: Violation | None = None

    def check(self, state: JawState, target: FrameTarget) -> Violation | None:
        """The first limit that the target or the state exceeds (None if all hold); counted.

        Target first (rotation and condyle shift from IP, incisor and angular speed), then the state,
        then the incisor's tracking error; the values come from one compiled call
        (:func:`jaw_tasks.core.plausibility_kernels.monitor_values`).
        """
        values = monitor_values(target.R, target.p_m, target.v_m_s, target.omega_rad_s, state.R, state.com_m,
                                state.v_m_s, state.omega_rad_s, self.model.com_body_m, self._incisor_b, self._ip_R,
                                self._condyles_b, self._ip_condyles)
        bounds = self._bounds
        exceeded = np.flatnonzero(values > bounds)
        if not len(exceeded):
            return None
        k = int(exceeded[0])
        limit, of = VALUES[k]
        violation = Violation(limit, float(values[k]), float(bounds[k]), state.t_s, of)
        self.counts[violation.limit] += 1
        self.first = self.first or violation
        return violation


class TargetGuard:
    """The monitor applied to each step's target: pass it, hold the last plausible one, or stop.

    Parameters
    ----------
    monitor : PlausibilityMonitor
        Its ``limits.action`` decides: ``'stop'`` returns the violation as fatal, ``'hold'``
        replaces the target by the last plausible one (counted in :attr:`held_steps`).
    """

    def __init__(self, monitor: PlausibilityMonitor) -> None:
        self.monitor = monitor
        self.held_steps = 0
        self._plausible: StepTarget | None = None

    def check(self, state: JawState, target: StepTarget) -> tuple[StepTarget, Violation | None, bool]:
        """``(target to track, violation or None, stop)`` for the step from ``state``."""
        if target.frame is None:
            return target, None, False
        violation = self.monitor.check(state, target.frame)
        if violation is None:
            self._plausible = target
            return target, None, False
        if self.monitor.limits.action == 'stop':
            return target, violation, True
        if self._plausible is not None:
            self.held_steps += 1
            return self._plausible, violation, False
        return target, violation, False
