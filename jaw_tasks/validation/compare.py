"""Agreement between one of our traces and ArtiSynth's: RMS and maximum difference, correlation, lag.

A :class:`Trace` holds both signals on the reference's sample times (ours interpolated there),
one column per axis or muscle. The metrics are computed per column and, for vector traces such
as the incisor displacement, on the Euclidean distance between the two points.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

#: Lags searched for the best alignment, s (either direction).
MAX_LAG_S = 0.2


@dataclass(frozen=True)
class Trace:
    """Ours and ArtiSynth's values of one quantity on the reference sample times.

    Attributes
    ----------
    name : str
        What it is, e.g. ``'incisor displacement'``.
    unit : str
        Unit of the values, e.g. ``'mm'`` or ``'N'``.
    t_s : (n,) ndarray
        Reference sample times, s.
    ours, theirs : (n, k) ndarray
        Our values (interpolated to ``t_s``) and the reference values.
    columns : tuple of str
        Column labels (``'x'``, ``'y'``, ``'z'`` or muscle names).
    vector : bool
        The columns are the components of one point's displacement (distance metrics apply).
    """

    name: str
    unit: str
    t_s: Array
    ours: Array
    theirs: Array
    columns: tuple[str, ...]
    vector: bool = False

    def __post_init__(self) -> None:
        if self.ours.shape != self.theirs.shape or self.ours.shape != (len(self.t_s), len(self.columns)):
            raise ValueError(f'{self.name}: ours {self.ours.shape}, theirs {self.theirs.shape}, '
                             f'{len(self.t_s)} times and {len(self.columns)} columns do not match')


@dataclass(frozen=True)
class Agreement:
    """Metrics of one column (or of the point distance, column ``'distance'``)."""

    column: str
    rms: float
    max_abs: float
    correlation: float
    lag_s: float
    reference_range: float


def correlation(a: Array, b: Array) -> float:
    """Pearson correlation of two 1-D signals; NaN when one of them is constant."""
    a, b = a - a.mean(), b - b.mean()
    denom = float(np.sqrt((a @ a) * (b @ b)))
    return float(a @ b) / denom if denom > 0 else float('nan')


def best_lag_s(t_s: Array, ours: Array, theirs: Array, max_lag_s: float = MAX_LAG_S) -> float:
    """Shift of ours (s; positive: ours lags behind) that minimises the RMS difference, on the sample grid."""
    if len(t_s) < 3:
        return 0.0
    dt = float(np.median(np.diff(t_s)))
    n = round(max_lag_s / dt)
    best, best_lag = np.inf, 0.0
    for k in range(-n, n + 1):
        shifted = np.interp(t_s + k * dt, t_s, ours)  # ours advanced by k samples
        inside = (t_s + k * dt >= t_s[0]) & (t_s + k * dt <= t_s[-1])
        if inside.sum() < len(t_s) // 2:
            continue
        rms = float(np.sqrt(np.mean((shifted[inside] - theirs[inside]) ** 2)))
        if rms < best - 1e-12:
            best, best_lag = rms, k * dt
    return best_lag


def agreement(trace: Trace) -> list[Agreement]:
    """Metrics per column, then (vector traces) of the distance between the two points."""
    out = []
    for j, column in enumerate(trace.columns):
        a, b = trace.ours[:, j], trace.theirs[:, j]
        d = a - b
        out.append(Agreement(column, float(np.sqrt(np.mean(d * d))), float(np.abs(d).max()), correlation(a, b),
                             best_lag_s(trace.t_s, a, b), float(b.max() - b.min())))
    if trace.vector:
        dist = np.linalg.norm(trace.ours - trace.theirs, axis=1)
        out.append(Agreement('distance', float(np.sqrt(np.mean(dist ** 2))), float(dist.max()), float('nan'),
                             float('nan'), float(np.linalg.norm(trace.theirs - trace.theirs[0], axis=1).max())))
    return out


def distance_rms(trace: Trace) -> float:
    """RMS of the distance between our point and ArtiSynth's (vector traces), in the trace's unit."""
    return float(np.sqrt(np.mean(np.sum((trace.ours - trace.theirs) ** 2, axis=1))))


def mean_correlation(trace: Trace, min_range: float = 0.0) -> float:
    """Mean correlation over the columns whose reference range exceeds ``min_range`` (NaN if none)."""
    values = [a.correlation for a in agreement(trace)[:len(trace.columns)] if a.reference_range > min_range
              and np.isfinite(a.correlation)]
    return float(np.mean(values)) if values else float('nan')
