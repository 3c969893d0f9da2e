r"""First-order excitation-activation dynamics (Thelen 2003, after Winters 1995; OpenSim's form).

.. math::

    \dot a = \frac{u - a}{\tau(u, a)}, \qquad
    \tau(u, a) = \begin{cases} \tau_{act} (0.5 + 1.5 a) & u > a \\
                              \tau_{deact} / (0.5 + 1.5 a) & u \le a \end{cases}

with excitation ``u`` and activation ``a`` in [0, 1] (OpenSim ``FirstOrderMuscleActivationDynamics``;
defaults those of OpenSim's ``Thelen2003Muscle``, 15 ms and 50 ms; sources in ``docs/model.md``).

One control step of length ``h`` integrates it semi-implicitly: the time constant is taken at the
step's start activation ``a`` and the excitation ``u`` is held, and the activation is implicit
(backward Euler), so the step is stable for every ``h``::

    a+ = (tau(u, a) a + h u) / (tau(u, a) + h)

``a+`` is the activation the muscles apply over the step. For a fixed ``a`` the map ``u -> a+`` is
continuous, piecewise linear with its kink at ``u = a`` (where ``a+ = a``) and strictly increasing,
so it is a bijection between an excitation interval and an activation interval:
:meth:`ActivationDynamics.reachable` gives that interval, :meth:`ActivationDynamics.excitation`
inverts the map exactly.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from jaw_inverse.errors import ControllerConfigError
from jaw_sim.config import check_range
from jaw_sim.errors import ConfigError

Array = NDArray[np.float64]

#: OpenSim ``Thelen2003Muscle`` defaults (Thelen 2003), s.
THELEN_ACTIVATION_TIME_CONSTANT_S = 0.015
THELEN_DEACTIVATION_TIME_CONSTANT_S = 0.050


@dataclass(frozen=True)
class ActivationDynamics:
    """Thelen/Winters first-order activation dynamics with two time constants.

    Parameters
    ----------
    activation_time_constant_s : float
        ``tau_act``, s, in (0, 1].
    deactivation_time_constant_s : float
        ``tau_deact``, s, in (0, 1].
    """

    activation_time_constant_s: float = THELEN_ACTIVATION_TIME_CONSTANT_S
    deactivation_time_constant_s: float = THELEN_DEACTIVATION_TIME_CONSTANT_S

    def __post_init__(self) -> None:
        try:
            check_range('activation_time_constant_s', self.activation_time_constant_s, 0.0, 1.0, lo_open=True)
            check_range('deactivation_time_constant_s', self.deactivation_time_constant_s, 0.0, 1.0, lo_open=True)
        except ConfigError as err:
            raise ControllerConfigError(str(err)) from None

    def _rising_tau_s(self, a: Array) -> Array:
        return self.activation_time_constant_s * (0.5 + 1.5 * a)

    def _falling_tau_s(self, a: Array) -> Array:
        return self.deactivation_time_constant_s / (0.5 + 1.5 * a)

    def time_constant_s(self, excitation: ArrayLike, activation: ArrayLike) -> Array:
        """``tau(u, a)``, s, elementwise."""
        u, a = np.asarray(excitation, dtype=float), np.asarray(activation, dtype=float)
        return np.where(u > a, self._rising_tau_s(a), self._falling_tau_s(a))

    def rate_per_s(self, excitation: ArrayLike, activation: ArrayLike) -> Array:
        """``da/dt = (u - a) / tau(u, a)``, 1/s, elementwise."""
        u, a = np.asarray(excitation, dtype=float), np.asarray(activation, dtype=float)
        return (u - a) / self.time_constant_s(u, a)

    def next_activation(self, activation: ArrayLike, excitation: ArrayLike, h_s: float) -> Array:
        """Activation over the step of length ``h_s`` from ``activation`` with ``excitation`` held."""
        a, u = np.asarray(activation, dtype=float), np.asarray(excitation, dtype=float)
        tau = self.time_constant_s(u, a)
        return (tau * a + h_s * u) / (tau + h_s)

    def reachable(self, activation: ArrayLike, lower: ArrayLike, upper: ArrayLike,
                  h_s: float) -> tuple[Array, Array]:
        """Activations reachable in one step from ``activation`` with excitations in ``[lower, upper]``."""
        return self.next_activation(activation, lower, h_s), self.next_activation(activation, upper, h_s)

    def excitation(self, activation: ArrayLike, next_activation: ArrayLike, h_s: float) -> Array:
        """The excitation that takes ``activation`` to ``next_activation`` in one step (exact inverse)."""
        a, a_next = np.asarray(activation, dtype=float), np.asarray(next_activation, dtype=float)
        tau = np.where(a_next > a, self._rising_tau_s(a), self._falling_tau_s(a))
        return (a_next * (tau + h_s) - tau * a) / h_s

    def integrate(self, excitations: ArrayLike, initial_activation: ArrayLike, h_s: float) -> Array:
        """Activations of each step (n_steps, n) driven by ``excitations`` (n_steps, n) from ``initial_activation``."""
        u = np.asarray(excitations, dtype=float)
        out = np.empty_like(u)
        a = np.asarray(initial_activation, dtype=float)
        for i in range(u.shape[0]):
            a = out[i] = self.next_activation(a, u[i], h_s)
        return out
