"""A tracking recording as jaw poses in the skull frame, ready for a target stream.

:func:`recording_poses` takes any :class:`~jaw_tasks.io.recording.TrackingRecording`: a pose
recording (its positions of a named body point turned into body-origin positions, its frame into
the skull frame with the registration's transform) or a marker recording (a rigid fit per frame,
with a registration from a static trial or the body coordinates the file carries). Dropouts stay
in the result, flagged, with the fit residual per frame.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from jaw_sim.model import JawModel
from jaw_tasks.core.tracking import Registration, RigidTransform, fit_poses
from jaw_tasks.io.recording import Array, TrackingFileError, TrackingRecording


class RecordedPoses(NamedTuple):
    """Body-frame poses in the skull frame per sample.

    Attributes
    ----------
    times_s : (n,)
    R : (n, 3, 3)
        NaN for a dropout.
    p_m : (n, 3)
        Body-frame origin, m; NaN for a dropout.
    residual_m : (n,)
        RMS marker residual of the fit, m (0 for a pose recording, NaN for a dropout).
    """

    times_s: Array
    R: Array
    p_m: Array
    residual_m: Array

    @property
    def dropout(self) -> NDArray[np.bool_]:
        """Samples without a pose."""
        return np.asarray(~(np.isfinite(self.R).all(axis=(1, 2)) & np.isfinite(self.p_m).all(axis=1)), dtype=np.bool_)


def recording_poses(recording: TrackingRecording, model: JawModel, registration: Registration | None = None, *,
                    displacement_from: RigidTransform | None = None) -> RecordedPoses:
    """The jaw poses of ``recording`` in the skull frame (see the module docstring).

    Parameters
    ----------
    recording : TrackingRecording
        Poses (of a body point) or markers.
    model : JawModel
        Gives the body points a pose's positions may refer to.
    registration : Registration, optional
        Tracker-to-skull transform and cluster body coordinates. Without one, a recording in the
        ``skull`` frame is taken as is and a marker recording needs ``marker_body_m``.
    displacement_from : RigidTransform, optional
        Read a pose recording's values as **displacements** from this body pose (a posture, in the
        skull frame): its positions are the displacement ``d`` of the body point ``recording.point``
        from where that point is in the posture, its orientations the rotation ``Q`` from the
        posture about that point. The body pose is then ``R = Q R_0``, the point at ``R_0 b + p_0 +
        d`` (``d`` and ``Q`` in the recording's frame, turned by the registration's rotation).

    Raises
    ------
    TrackingFileError
        A recording in a tracker frame without a registration, or markers whose body coordinates
        are unknown.
    """
    if recording.frame != 'skull' and registration is None:
        raise TrackingFileError(f'{recording.source}: positions are in frame {recording.frame!r}; give a registration '
                                f'(tracker to skull) or declare the frame skull')
    if recording.R is not None and recording.p_m is not None:  # has_pose: R and p_m come together
        to_skull = registration.tracker_to_skull if registration is not None else RigidTransform.identity()
        R = np.einsum('ij,njk->nik', to_skull.R, recording.R)
        point = model.body_points_m[model.point_index(recording.point)]
        if displacement_from is None:
            at = to_skull.apply(recording.p_m)
        else:
            R = R @ displacement_from.R
            at = displacement_from.apply(point) + recording.p_m @ to_skull.R.T
        p = at - R @ point
        residual = np.where(recording.pose_valid(), 0.0, np.nan)
        return RecordedPoses(recording.times_s, R, p, residual)
    if displacement_from is not None:
        raise TrackingFileError(f'{recording.source}: a displacement reading applies to pose files (CSV, ArtiSynth '
                                f'probes), not to markers')
    if registration is None:
        if recording.marker_body_m is None:
            raise TrackingFileError(f'{recording.source}: markers without body coordinates; give a registration '
                                    f'from a static trial (jaw_tasks.core.tracking.register_static_trial)')
        registration = Registration(RigidTransform.identity(), recording.marker_names, recording.marker_body_m)
    fits = fit_poses(recording.marker_names, recording.markers_m, registration)
    return RecordedPoses(recording.times_s, fits.R, fits.p_m, fits.residual_m)
