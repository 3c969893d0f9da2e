"""State of the jaw fragment: pose and twist about the centre of mass."""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from jaw_sim.rotations import through_quaternion

Array = NDArray[np.float64]


class JawState(NamedTuple):
    """Pose and velocity of the jaw at time ``t_s``.

    Parameters
    ----------
    R : (3, 3) ndarray
        Orientation: ``x_world = R x_body + p`` (body frame = world frame at IP).
    com_m : (3,) ndarray
        World position of the centre of mass, m.
    v_m_s : (3,) ndarray
        World velocity of the centre of mass, m/s.
    omega_rad_s : (3,) ndarray
        Angular velocity in world coordinates, rad/s.
    t_s : float
        Time, s.
    """

    R: Array
    com_m: Array
    v_m_s: Array
    omega_rad_s: Array
    t_s: float = 0.0

    @classmethod
    def from_pose(cls, R: Array, p_m: Array, com_body_m: Array, t_s: float = 0.0) -> JawState:
        """State at rest with body-frame pose ``(R, p_m)`` (p: world position of the body origin, m)."""
        R = np.array(R, dtype=float)
        return cls(R, np.asarray(p_m, dtype=float) + R @ com_body_m, np.zeros(3), np.zeros(3), float(t_s))

    def body_origin_m(self, com_body_m: Array) -> Array:
        """World position ``p`` of the body-frame origin, m."""
        return self.com_m - self.R @ com_body_m

    def point_m(self, body_point_m: Array, com_body_m: Array) -> Array:
        """World position(s) of body point(s) given in body coordinates, m (shape (3,) or (n, 3))."""
        return self.com_m + (np.asarray(body_point_m) - com_body_m) @ self.R.T

    @property
    def twist(self) -> Array:
        """Generalised velocity ``u = (v_com, omega)`` (m/s, rad/s), shape (6,)."""
        return np.concatenate([self.v_m_s, self.omega_rad_s])

    def as_received(self, com_body_m: Array) -> JawState:
        """The state as a controller receives it from a pose message (``/jaw/state``).

        The message carries the body-origin position and R as a unit quaternion; the receiver
        rebuilds ``com = p + R' com_body`` with the rounded ``R'``
        (:func:`jaw_sim.rotations.through_quaternion`). Velocities pass unchanged.
        """
        R = through_quaternion(self.R)
        return self._replace(R=R, com_m=self.body_origin_m(com_body_m) + R @ com_body_m)

    def message_exact(self, com_body_m: Array, max_iterations: int = 8) -> JawState:
        """The nearby state (within ~1e-16) that a pose message carries exactly.

        Repeats :meth:`as_received` until it no longer changes the state (one or two rounds), so
        a run started here and one started from its first recorded ``/jaw/state`` message are
        identical, which matters for replaying unstable tasks such as unilateral clenches.
        """
        state = self
        for _ in range(max_iterations):
            received = state.as_received(com_body_m)
            if np.array_equal(received.R, state.R) and np.array_equal(received.com_m, state.com_m):
                return state
            state = received
        return state

    def with_twist(self, u: Array) -> JawState:
        """Copy with generalised velocity ``u = (v_com, omega)``."""
        return self._replace(v_m_s=np.array(u[:3], dtype=float), omega_rad_s=np.array(u[3:], dtype=float))
