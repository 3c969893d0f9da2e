"""Synthetic jaw-tracking streams for the motion-capture tests (like a measured recording: 67 Hz,
irregular 14-15 ms intervals, quantised to 0.01 mm at the incisor and 0.01 rad, opening to 12 deg)."""
from __future__ import annotations

from functools import lru_cache

import numpy as np

from jaw_sim.model import build_model
from jaw_sim.rotations import exp_so3, log_so3
from jaw_tasks.core.postures import posture


@lru_cache(maxsize=1)
def _setup():
    model = build_model()
    rest, opened = posture('REST'), posture('OPEN')
    return model, rest, opened, log_so3(opened.R @ rest.R.T)


def incisor_b():
    model = _setup()[0]
    return model.body_points_m[model.point_index('lower_incisor')]


def true_pose(t_s: float, period_s: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """REST -> OPEN -> REST in ``period_s`` (cosine profile, geodesic rotation); body-origin pose."""
    _, rest, opened, w = _setup()
    s = 0.5 * (1 - np.cos(2 * np.pi * min(max(t_s, 0.0), period_s) / period_s))
    return exp_so3(s * w) @ rest.R, rest.p_m + s * (opened.p_m - rest.p_m)


def tracker_samples(duration_s: float, quantise: bool = True, seed: int = 1,
                    period_s: float = 1.0) -> list[tuple[float, np.ndarray, np.ndarray]]:
    """Samples ``(t_s, R, p_m)`` of :func:`true_pose` at 14-15 ms intervals; quantised as a tracker reports them."""
    rng = np.random.default_rng(seed)
    b = incisor_b()
    t, out = 0.0, []
    while t <= duration_s + 0.05:
        R, p = true_pose(t, period_s)
        if quantise:
            R = exp_so3(np.round(log_so3(R) / 0.01) * 0.01)
            p = np.round((R @ b + p) / 1e-5) * 1e-5 - R @ b  # the incisor, 0.01 mm
        out.append((t, R, p))
        t += rng.uniform(0.014, 0.015)
    return out
