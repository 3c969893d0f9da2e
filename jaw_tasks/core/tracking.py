"""Markers to a jaw pose: least-squares rigid fits, a static-trial registration, per-frame residuals.

A tracker sees markers on a splint fixed to the jaw (the *cluster*) and, often, markers on the head.
A :class:`Registration` holds what turns its frames into jaw poses in the model's skull frame:
the transform from the tracker frame to the skull frame and each cluster marker's position in the
jaw body frame. :func:`register_static_trial` finds both from a static trial at the intercuspal
position (IP, whose pose the model knows). :func:`fit_poses` then fits the body pose to every
frame (Kabsch, :meth:`scipy.spatial.transform.Rotation.align_vectors`); a frame with fewer than
three visible cluster markers is a dropout (NaN pose), never a guess.
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from jaw_tasks.core.errors import TaskError

Array = NDArray[np.float64]
#: Fewest visible markers that fix a rigid pose.
MIN_MARKERS = 3
#: Smallest spread (m) of the markers about their best-fit line for a well-posed fit.
MIN_SPREAD_M = 1e-4


class TrackingError(TaskError):
    """Marker data cannot give a pose (too few or collinear markers, unknown marker names)."""


class RigidTransform(NamedTuple):
    """``x_to = R x_from + p_m`` (m)."""

    R: Array
    p_m: Array

    @classmethod
    def identity(cls) -> RigidTransform:
        """The transform that changes nothing."""
        return cls(np.eye(3), np.zeros(3))

    def apply(self, x_m: Array) -> Array:
        """Transform points ``x_m`` (..., 3), m."""
        return np.asarray(x_m) @ self.R.T + self.p_m


class RigidFit(NamedTuple):
    """A fitted pose ``measured ~ R body + p_m`` and its RMS marker residual (m)."""

    R: Array
    p_m: Array
    residual_m: float


def fit_rigid(body_m: Array, measured_m: Array) -> RigidFit:
    """Least-squares rigid transform taking ``body_m`` (k, 3) onto ``measured_m`` (k, 3), k >= 3.

    Raises
    ------
    TrackingError
        Fewer than three points, or points (nearly) on a line (the rotation about it is undetermined).
    """
    body, measured = np.asarray(body_m, dtype=float), np.asarray(measured_m, dtype=float)
    if len(body) < MIN_MARKERS or body.shape != measured.shape:
        raise TrackingError(f'rigid fit: needs >= {MIN_MARKERS} corresponding points, '
                            f'got {body.shape}, {measured.shape}')
    cb, cm = body.mean(axis=0), measured.mean(axis=0)
    spread = np.linalg.svd(body - cb, compute_uv=False)
    if spread[1] < MIN_SPREAD_M * np.sqrt(len(body)):
        raise TrackingError(f'rigid fit: the {len(body)} points lie on a line (spread {spread[1]:.2e} m); '
                            f'the rotation about it is undetermined')
    rotation, _ = Rotation.align_vectors(measured - cm, body - cb)
    R = rotation.as_matrix()
    p = cm - R @ cb
    residual = measured - (body @ R.T + p)
    return RigidFit(R, p, float(np.sqrt((residual * residual).sum(axis=1).mean())))


@dataclass(frozen=True)
class Registration:
    """How tracker data become jaw poses in the skull frame.

    Parameters
    ----------
    tracker_to_skull : RigidTransform
        ``x_skull = R x_tracker + p``.
    cluster_names : tuple of str
        Names of the markers on the jaw.
    cluster_body_m : (k, 3)
        Their positions in the jaw body frame, m.
    """

    tracker_to_skull: RigidTransform
    cluster_names: tuple[str, ...]
    cluster_body_m: Array


def _static_positions(names: Sequence[str], marker_names: Sequence[str], markers_m: Array) -> Array:
    missing = [n for n in names if n not in marker_names]
    if missing:
        raise TrackingError(f'static trial: marker(s) {missing} not in the recording (it has {list(marker_names)})')
    selected = np.asarray(markers_m, dtype=float)[:, [list(marker_names).index(n) for n in names]]
    seen = np.isfinite(selected).all(axis=2, keepdims=True)
    count = seen.sum(axis=0)
    mean = np.where(count > 0, np.where(seen, selected, 0.0).sum(axis=0) / np.maximum(count, 1), np.nan)
    unseen = [n for n, x in zip(names, mean) if not np.isfinite(x).all()]
    if unseen:
        raise TrackingError(f'static trial: marker(s) {unseen} never seen')
    return mean


def register_static_trial(marker_names: Sequence[str], markers_m: Array, cluster_names: Sequence[str],
                          ip_R: Array, ip_p_m: Array, *, skull_markers_m: Mapping[str, Array] | None = None,
                          tracker_to_skull: RigidTransform | None = None) -> Registration:
    """Registration from a static trial at IP (markers averaged over its frames, NaN ignored).

    Parameters
    ----------
    marker_names : sequence of str
        Names of the recording's markers.
    markers_m : (n, k, 3)
        The static trial's marker positions in the tracker frame, m.
    cluster_names : sequence of str
        The markers on the jaw (>= 3, not on a line).
    ip_R, ip_p_m : (3, 3), (3,)
        Pose of the jaw body frame at IP in the skull frame (:func:`jaw_tasks.core.postures.posture`).
    skull_markers_m : mapping of str to (3,), optional
        Head markers and their known positions in the skull frame, m; with >= 3 of them the
        tracker-to-skull transform is fitted from the trial.
    tracker_to_skull : RigidTransform, optional
        The transform when it is known instead (default: identity, the tracker reports in the skull frame).

    Raises
    ------
    TrackingError
        A named marker is missing or never seen, or both ways to the skull frame were given.
    """
    if skull_markers_m is not None and tracker_to_skull is not None:
        raise TrackingError('registration: give skull_markers_m or tracker_to_skull, not both')
    if skull_markers_m is not None:
        names = list(skull_markers_m)
        seen = _static_positions(names, marker_names, markers_m)
        fit = fit_rigid(seen, np.array([skull_markers_m[n] for n in names], dtype=float))
        tracker_to_skull = RigidTransform(fit.R, fit.p_m)
    transform = tracker_to_skull or RigidTransform.identity()
    in_skull = transform.apply(_static_positions(cluster_names, marker_names, markers_m))
    ip_R = np.asarray(ip_R, dtype=float)
    body = (in_skull - np.asarray(ip_p_m, dtype=float)) @ ip_R  # R^T (x - p), row-wise
    fit_rigid(body, in_skull)  # refuses fewer than three or collinear cluster markers
    return Registration(transform, tuple(cluster_names), body)


class PoseFits(NamedTuple):
    """Per-frame jaw poses fitted to markers.

    Attributes
    ----------
    R : (n, 3, 3)
        Body orientation in the skull frame (NaN for a dropout).
    p_m : (n, 3)
        Body-frame origin in the skull frame, m (NaN for a dropout).
    residual_m : (n,)
        RMS distance of the visible cluster markers from the fitted cluster, m (NaN for a dropout).
    visible : (n,)
        Number of cluster markers seen.
    """

    R: Array
    p_m: Array
    residual_m: Array
    visible: NDArray[np.intp]

    @property
    def dropout(self) -> NDArray[np.bool_]:
        """Frames without a pose (fewer than three visible markers)."""
        return self.visible < MIN_MARKERS


def fit_poses(marker_names: Sequence[str], markers_m: Array, registration: Registration) -> PoseFits:
    """Fit the jaw pose to each frame of ``markers_m`` (n, k, 3, tracker frame, NaN = not seen)."""
    missing = [n for n in registration.cluster_names if n not in marker_names]
    if missing:
        raise TrackingError(f'pose fit: cluster marker(s) {missing} not in the recording (it has {list(marker_names)})')
    columns = [list(marker_names).index(n) for n in registration.cluster_names]
    cluster = registration.tracker_to_skull.apply(np.asarray(markers_m, dtype=float)[:, columns])
    n = len(cluster)
    R, p, residual = np.full((n, 3, 3), np.nan), np.full((n, 3), np.nan), np.full(n, np.nan)
    seen = np.asarray(np.isfinite(cluster).all(axis=2), dtype=bool)
    for i in range(n):
        if seen[i].sum() < MIN_MARKERS:
            continue
        try:
            R[i], p[i], residual[i] = fit_rigid(registration.cluster_body_m[seen[i]], cluster[i, seen[i]])
        except TrackingError:  # the visible markers are on a line: no pose either
            seen[i] = False
    return PoseFits(R, p, residual, seen.sum(axis=1))


def body_points_at(R: Array, p_m: Array, body_points_m: Array) -> Array:
    """World positions (n, k, 3) of body points ``body_points_m`` (k, 3) for poses ``R`` (n, 3, 3), ``p_m`` (n, 3)."""
    return np.einsum('nij,kj->nki', R, np.asarray(body_points_m, dtype=float)) + p_m[:, None, :]


def origin_from_point(R: Array, p_point_m: Array, body_point_m: Array) -> Array:
    """Body-origin positions (n, 3) from the positions of the body point ``body_point_m`` (3,): ``p - R b``."""
    return p_point_m - R @ np.asarray(body_point_m, dtype=float)


def compose(a: RigidTransform, b: RigidTransform) -> RigidTransform:
    """``a`` after ``b``: ``x -> a(b(x))``."""
    return RigidTransform(a.R @ b.R, a.R @ b.p_m + a.p_m)


def inverse(a: RigidTransform) -> RigidTransform:
    """The transform undoing ``a``."""
    return RigidTransform(a.R.T, -a.R.T @ a.p_m)


def body_in_rigid_body(static_pose: RigidTransform, ip_R: Array, ip_p_m: Array,
                       tracker_to_skull: RigidTransform | None = None) -> RigidTransform:
    """Registration of a driver's rigid body from a static trial at IP: the jaw body frame in the rigid body's frame.

    A tracker driver reports its rigid body (the splint) as a pose ``static_pose`` in the tracker
    frame. At IP the jaw body pose in the skull frame is ``(ip_R, ip_p_m)``, so the jaw body frame
    seen from the rigid body is ``(T_ts static_pose)^-1 T_ip``; every later driver pose ``T`` gives the
    jaw pose ``T_ts T body_in_rigid_body`` (:func:`jaw_pose_from_driver`).
    """
    to_skull = tracker_to_skull or RigidTransform.identity()
    ip = RigidTransform(np.asarray(ip_R, dtype=float), np.asarray(ip_p_m, dtype=float))
    return compose(inverse(compose(to_skull, static_pose)), ip)


def jaw_pose_from_driver(driver_pose: RigidTransform, tracker_to_skull: RigidTransform,
                         body_in_rigid: RigidTransform) -> RigidTransform:
    """The jaw body pose in the skull frame from a driver's rigid-body pose in the tracker frame."""
    return compose(compose(tracker_to_skull, driver_pose), body_in_rigid)
