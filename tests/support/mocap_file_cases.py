"""Tracking files for the file-reading tests: markers in a tracker frame with a static trial at IP (a jaw cluster and
head markers), and a 67 Hz pose CSV with a run of dropouts."""
from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from jaw_sim.model import build_model
from jaw_sim.rotations import exp_so3, log_so3, quaternion_xyzw
from jaw_tasks.core.postures import posture
from jaw_tasks.core.tracking import RigidTransform, body_points_at, inverse
from jaw_tasks.io.csv_tracking import write_csv_tracking
from jaw_tasks.io.export import recording_from_poses
from jaw_tasks.io.recording import TrackingRecording
from tests.support.mocap_streams import true_pose

#: The tracker frame in the skull frame (x_skull = R x_tracker + p): 35 degrees about a skew axis, 0.1-0.3 m away.
TRACKER_TO_SKULL = RigidTransform(Rotation.from_rotvec(np.radians(35.0) * np.array([0.3, -0.5, 0.81])
                                                       / np.linalg.norm([0.3, -0.5, 0.81])).as_matrix(),
                                  np.array([0.12, -0.31, 0.205]))
#: Jaw markers (a splint in front of the incisors) in the jaw body frame, m.
CLUSTER_NAMES = ('j1', 'j2', 'j3', 'j4')
CLUSTER_BODY_M = np.array([[0.0, -0.095, -0.035], [0.02, -0.09, -0.03], [-0.02, -0.09, -0.03],
                           [0.0, -0.088, -0.05]])
#: Head markers and their skull coordinates, m.
HEAD_NAMES = ('h1', 'h2', 'h3')
HEAD_SKULL_M = np.array([[0.0, -0.1, 0.05], [0.06, -0.04, 0.06], [-0.06, -0.04, 0.06]])
RATE_HZ = 100.0


def opening_from_ip(t_s: np.ndarray, start_s: float, duration_s: float,
                    fraction: float = 0.3) -> tuple[np.ndarray, np.ndarray]:
    """Body poses (R, p_m): at IP until ``start_s``, then ``fraction`` of the way to OPEN (cosine profile, geodesic)."""
    ip, opened = posture('IP'), posture('OPEN')
    w = log_so3(opened.R @ ip.R.T)
    s = fraction * (1 - np.cos(np.pi * np.clip((t_s - start_s) / duration_s, 0.0, 1.0))) / 2
    R = np.array([exp_so3(si * w) @ ip.R for si in s])
    return R, ip.p_m + s[:, None] * (opened.p_m - ip.p_m)


def static_then_moving(static_s: float = 1.0, moving_s: float = 0.5) -> tuple[TrackingRecording, np.ndarray,
                                                                                 np.ndarray]:
    """The recording (markers in the tracker frame, 100 Hz), and the true body poses (R, p_m) per frame."""
    t = np.arange(round((static_s + moving_s) * RATE_HZ) + 1) / RATE_HZ
    R, p = opening_from_ip(t, static_s, moving_s)
    to_tracker = inverse(TRACKER_TO_SKULL)
    cluster = to_tracker.apply(body_points_at(R, p, CLUSTER_BODY_M))
    head = np.broadcast_to(to_tracker.apply(HEAD_SKULL_M), (len(t), len(HEAD_NAMES), 3))
    markers = np.concatenate([cluster, head], axis=1)
    return (TrackingRecording(t, frame='tracker', marker_names=CLUSTER_NAMES + HEAD_NAMES, markers_m=markers,
                              source='static_then_moving'), R, p)


def write_dropout_csv(path: Path, first_missing: int, n_missing: int, n: int = 34,
                      markers_only: bool = False) -> tuple[Path, np.ndarray, np.ndarray]:
    """REST -> OPEN (``true_pose``) at 67 Hz (15 ms), rows ``first_missing`` .. + ``n_missing`` empty (dropouts).

    A pose CSV of the incisor (mm, quaternions), or with ``markers_only`` the landmark markers.
    Returns the path, the sample times and the indices of the missing rows.
    """
    t = np.arange(n) * 0.015
    poses = [true_pose(ti) for ti in t]
    R = np.array([r for r, _ in poses])
    recording = recording_from_poses(t, np.array([quaternion_xyzw(r) for r in R]), np.array([p for _, p in poses]),
                                     build_model(), rate_hz=1 / 0.015)
    missing = np.arange(first_missing, min(first_missing + n_missing, n))
    markers, R_out, p_out = recording.markers_m.copy(), recording.R.copy(), recording.p_m.copy()
    markers[missing], R_out[missing], p_out[missing] = np.nan, np.nan, np.nan
    out = TrackingRecording(recording.times_s, marker_names=() if not markers_only else recording.marker_names,
                            markers_m=markers if markers_only else np.zeros((n, 0, 3)),
                            R=None if markers_only else R_out, p_m=None if markers_only else p_out,
                            point='lower_incisor', source=path.name)
    write_csv_tracking(out, path)
    return path, recording.times_s, missing
