"""Peck Hill-type muscle law (ArtiSynth ``PeckAxialMuscle``), vectorised over muscle lines.

Tension along the line, N::

    F = Fmax (a FL(l) + pf FP(l)) + d dl/dt
    n  = (l - tr lopt) / ((1 - tr) lopt)
    FL = (1 + cos 2 pi n) / 2        for 0.5 < n < 1.5, else 0
    FP = clip((l - lopt) / (lmax - lopt), 0, 1)

No force-velocity relation; F is not clamped at zero (data README section 3.3).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


@dataclass(frozen=True)
class MuscleLaw:
    """Per-line parameters of the Peck law (arrays of shape (n,), SI units)."""

    max_force_N: Array
    opt_length_m: Array
    max_length_m: Array
    tendon_ratio: Array
    passive_fraction: Array
    damping_Ns_per_m: Array

    def active_length_tension(self, length_m: Array) -> tuple[Array, Array]:
        """Return ``FL(l)`` (dimensionless) and ``dFL/dl`` (1/m) for each line."""
        fibre = (1.0 - self.tendon_ratio) * self.opt_length_m
        n = (length_m - self.tendon_ratio * self.opt_length_m) / fibre
        inside = (n > 0.5) & (n < 1.5)
        phase = 2.0 * np.pi * n
        fl = np.where(inside, 0.5 * (1.0 + np.cos(phase)), 0.0)
        dfl = np.where(inside, -np.pi * np.sin(phase) / fibre, 0.0)
        return fl, dfl

    def passive_length_tension(self, length_m: Array) -> tuple[Array, Array]:
        """Return ``FP(l)`` (dimensionless, in [0, 1]) and ``dFP/dl`` (1/m) for each line."""
        span = self.max_length_m - self.opt_length_m
        ramp = (length_m - self.opt_length_m) / span
        inside = (ramp > 0.0) & (ramp < 1.0)
        return np.clip(ramp, 0.0, 1.0), np.where(inside, 1.0 / span, 0.0)

    def tension(self, activation: Array, length_m: Array, rate_m_s: Array) -> Array:
        """Total tension F (N) of each line for line activations in [0, 1]."""
        fl, _ = self.active_length_tension(length_m)
        fp, _ = self.passive_length_tension(length_m)
        return self.max_force_N * (activation * fl + self.passive_fraction * fp) + self.damping_Ns_per_m * rate_m_s
