"""A run's jaw motion as a tracking recording (``jaw-lab export``): poses and landmark markers.

The run's pose (one row per step) is resampled at the tracking rate (the rows at the sample times,
interpolated on SE(3) between steps) and written as the body-frame pose with the incisor as its
point, plus the model's landmarks (incisor, condyles, molars) as markers with their body
coordinates, so a marker reader can fit the pose back without a static trial.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from jaw_sim.config import check_range
from jaw_sim.model import JawModel
from jaw_tasks.core.timeseries import TimeSeries
from jaw_tasks.core.tracking import body_points_at
from jaw_tasks.io.recording import Array, TrackingRecording

#: Body points written as markers.
LANDMARKS = ('lower_incisor', 'right_condyle', 'left_condyle', 'right_molar', 'left_molar')


def recording_from_series(series: TimeSeries, model: JawModel, rate_hz: float = 100.0, *,
                          noise_m: float = 0.0, drop_fraction: float = 0.0, seed: int = 0,
                          source: str = 'run') -> TrackingRecording:
    """The run's motion sampled at ``rate_hz`` (:func:`recording_from_poses` of its pose columns)."""
    return recording_from_poses(series['t_s'], series['quaternion'], series['p_m'], model, rate_hz, noise_m=noise_m,
                                drop_fraction=drop_fraction, seed=seed, source=source)


def recording_from_poses(t_s: Array, quaternion_xyzw: Array, p_m: Array, model: JawModel, rate_hz: float = 100.0, *,
                         noise_m: float = 0.0, drop_fraction: float = 0.0, seed: int = 0,
                         source: str = 'run') -> TrackingRecording:
    """Body-frame poses (one per step) sampled at ``rate_hz`` as a pose + marker recording in the skull frame.

    Parameters
    ----------
    t_s : (n,)
        Step times, s.
    quaternion_xyzw : (n, 4)
        Body orientations.
    p_m : (n, 3)
        Body-frame origins, m.
    model : JawModel
        For the landmark body points.
    rate_hz : float
        Sample rate of the recording, Hz.
    noise_m : float
        Standard deviation of Gaussian noise added to each marker coordinate, m (a simulated
        tracker); the pose columns stay exact.
    drop_fraction : float
        Fraction of frames dropped (all markers and the pose NaN), chosen at random (seeded).
    seed : int
        Seed of the noise and the dropped frames.
    """
    check_range('rate_hz', rate_hz, 0.0, 10000.0, lo_open=True)
    check_range('noise_m', noise_m, 0.0, 0.01)
    check_range('drop_fraction', drop_fraction, 0.0, 0.5)
    t = np.asarray(t_s, dtype=float)
    n = int(np.floor((t[-1] - t[0]) * rate_hz + 1e-9)) + 1
    times = t[0] + np.arange(n) / rate_hz
    R = Slerp(t, Rotation.from_quat(quaternion_xyzw))(times).as_matrix()
    p = np.stack([np.interp(times, t, np.asarray(p_m)[:, k]) for k in range(3)], axis=1)
    body = model.body_points_m[[model.point_index(name) for name in LANDMARKS]]
    markers = body_points_at(R, p, body)
    incisor = markers[:, 0].copy()
    rng = np.random.default_rng(seed)
    if noise_m > 0:
        markers = markers + rng.normal(scale=noise_m, size=markers.shape)
    if drop_fraction > 0:
        dropped = rng.choice(n, size=round(drop_fraction * n), replace=False)
        markers[dropped], R[dropped], incisor[dropped] = np.nan, np.nan, np.nan
    return TrackingRecording(times, frame='skull', marker_names=LANDMARKS, markers_m=markers, R=R, p_m=incisor,
                             point='lower_incisor', marker_body_m=body, source=source)
