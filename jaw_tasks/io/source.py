"""A tracking file replayed as a tracker would stream it (the logic of the ``mocap_source`` node).

:class:`RecordedSource` reads the file, turns it into skull-frame body poses
(:func:`jaw_tasks.io.poses.recording_poses`) and hands out the samples that are due: every sample
stamped ``t_k - t_0`` (the first sample at time 0, in the simulation's clock) once the caller's
clock reaches it (minus a lookahead, for lock-step pacing). Dropouts are counted and skipped,
never sent: the receiver interpolates across them.
"""
from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np

from jaw_sim.model import JawModel
from jaw_sim.rotations import matrix_from_quaternion_xyzw
from jaw_tasks.core.tracking import Registration, RigidTransform
from jaw_tasks.io.formats import read_tracking
from jaw_tasks.io.poses import RecordedPoses, recording_poses
from jaw_tasks.io.recording import Array, TrackingFileError


def transform_from_pose7(values: list[float] | tuple[float, ...]) -> RigidTransform:
    """``[x, y, z, qx, qy, qz, qw]`` (m, unit quaternion) as a transform; raises naming the parameter."""
    if len(values) != 7 or not np.isfinite(values).all() or np.linalg.norm(values[3:]) < 1e-9:
        raise TrackingFileError(f'tracker_to_skull: expected [x_m, y_m, z_m, qx, qy, qz, qw] with a non-zero '
                                f'quaternion, got {list(values)}')
    return RigidTransform(matrix_from_quaternion_xyzw(np.asarray(values[3:], dtype=float)),
                          np.asarray(values[:3], dtype=float))


class RecordedSource:
    """Samples of a tracking file, released by time (see the module docstring).

    Parameters
    ----------
    path : str or Path
        The tracking file (C3D, TRC, CSV, ArtiSynth probes).
    model : JawModel
        For the body point of pose positions.
    fmt, length_unit, angle_unit, frame, point, orientation_probe, probe_rate_hz
        Read options (:func:`jaw_tasks.io.formats.read_tracking`).
    tracker_to_skull : RigidTransform, optional
        Registration of a tracker-frame file (markers then need body coordinates in the file).
    """

    def __init__(self, path: str | Path, model: JawModel, fmt: str = 'auto', *, length_unit: str | None = None,
                 angle_unit: str | None = None, frame: str | None = None, point: str | None = None,
                 orientation_probe: str | None = None, probe_rate_hz: float | None = None,
                 tracker_to_skull: RigidTransform | None = None) -> None:
        recording = read_tracking(path, fmt, length_unit=length_unit, angle_unit=angle_unit, frame=frame, point=point,
                                  orientation_probe=orientation_probe, probe_rate_hz=probe_rate_hz)
        registration = None
        if tracker_to_skull is not None:
            body = recording.marker_body_m
            if not recording.has_pose and body is None:
                raise TrackingFileError(f'{recording.source}: markers without body coordinates; register them from '
                                        f'a static trial (jaw_tasks.core.tracking.register_static_trial)')
            registration = Registration(tracker_to_skull, recording.marker_names,
                                        body if body is not None else np.zeros((len(recording.marker_names), 3)))
        self.recording = recording
        self.poses: RecordedPoses = recording_poses(recording, model, registration)
        self.stamps_ns = np.round((self.poses.times_s - self.poses.times_s[0]) * 1e9).astype(np.int64)
        self._next = 0
        #: Samples sent and samples skipped (no pose).
        self.sent = self.dropouts = 0

    @property
    def done(self) -> bool:
        """True once every sample is out (sent or counted as a dropout)."""
        return self._next >= len(self.stamps_ns)

    @property
    def last_stamp_ns(self) -> int:
        """Stamp of the last sample, ns."""
        return int(self.stamps_ns[-1])

    @property
    def mean_residual_m(self) -> float:
        """Mean marker-fit residual of the samples with a pose, m (0 for pose files)."""
        valid = ~self.poses.dropout
        return float(self.poses.residual_m[valid].mean()) if valid.any() else float('nan')

    def due(self, until_ns: int) -> Iterator[tuple[int, Array | None, Array | None, float]]:
        """The samples stamped up to ``until_ns`` not handed out yet: ``(t_ns, R, p_m, residual_m)``.

        A dropout comes as ``(t_ns, None, None, nan)`` and is counted; the others count as sent.
        """
        poses = self.poses
        while self._next < len(self.stamps_ns) and self.stamps_ns[self._next] <= until_ns:
            k = self._next
            self._next += 1
            if poses.dropout[k]:
                self.dropouts += 1
                yield int(self.stamps_ns[k]), None, None, float('nan')
                continue
            self.sent += 1
            yield int(self.stamps_ns[k]), poses.R[k], poses.p_m[k], float(poses.residual_m[k])
