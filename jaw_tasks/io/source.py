"""A tracking file replayed as a tracker would stream it (the logic of the ``mocap_source`` node).

:class:`RecordedSource` reads the file, registers it (:func:`jaw_tasks.io.registration.registration_for`),
turns it into skull-frame body poses (:func:`jaw_tasks.io.poses.recording_poses`) and hands out
the samples that are due: every sample stamped ``t_k - t_0`` (the first sample at time 0, in the
simulation's clock) once the caller's clock reaches it (minus a lookahead, for lock-step pacing).
Dropouts are counted and skipped, never sent: the receiver interpolates across them. A file's gaps
are known in advance: the longest (the time between two samples with a pose that has dropouts in
it) must not exceed ``max_gap_s``, else the file is refused before anything runs; in lock-step
(:meth:`RecordedSource.due` with ``through_gaps``) the sample after a gap goes out with the gap's
first dropout, so the receiver interpolates across the gap instead of waiting for it.
"""
from __future__ import annotations

from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from jaw_sim.model import JawModel
from jaw_tasks.core.postures import posture
from jaw_tasks.core.tracking import RigidTransform
from jaw_tasks.io.formats import read_tracking
from jaw_tasks.io.poses import RecordedPoses, recording_poses
from jaw_tasks.io.recording import DEFAULT_MAX_GAP_S, DEFAULT_REFERENCE_POSTURE, Array, TrackingFileError
from jaw_tasks.io.registration import RegistrationReport, registration_for, transform_from_values


class RecordedSource:
    """Samples of a tracking file, released by time (see the module docstring).

    Parameters
    ----------
    path : str or Path
        The tracking file (C3D, TRC, CSV, ArtiSynth probes).
    model : JawModel
        For the body point of pose positions and the reference posture.
    fmt, length_unit, angle_unit, frame, point, orientation_probe, probe_rate_hz
        Read options (:func:`jaw_tasks.io.formats.read_tracking`).
    tracker_to_skull : sequence of float, optional
        Registration of a tracker-frame file: 7, 12 or 16 values
        (:func:`jaw_tasks.io.registration.transform_from_values`, m).
    static_trial_s, marker_body_coordinates, skull_marker_coordinates
        A marker file's registration (:func:`jaw_tasks.io.registration.registration_for`): the
        static trial's length, s; files of marker coordinates.
    displacement_of : str, optional
        Read a pose file's values as displacements of this body point, with the rotation about it,
        from its place in ``reference_posture`` (:func:`jaw_tasks.io.poses.recording_poses`).
    reference_posture : str
        The posture of the static trial and of zero displacement (default IP: there ArtiSynth's
        jaw body frame is the skull frame).
    max_gap_s : float
        Longest gap bridged, s (see the module docstring); must be > 0.

    Raises
    ------
    TrackingFileError
        What the reader or the registration refuses, no sample with a pose, a gap longer than
        ``max_gap_s``, or ``displacement_of`` with ``point``.
    """

    def __init__(self, path: str | Path, model: JawModel, fmt: str = 'auto', *, length_unit: str | None = None,
                 angle_unit: str | None = None, frame: str | None = None, point: str | None = None,
                 orientation_probe: str | None = None, probe_rate_hz: float | None = None,
                 tracker_to_skull: Sequence[float] | None = None, static_trial_s: float | None = None,
                 marker_body_coordinates: str | None = None, skull_marker_coordinates: str | None = None,
                 displacement_of: str | None = None, reference_posture: str = DEFAULT_REFERENCE_POSTURE,
                 max_gap_s: float = DEFAULT_MAX_GAP_S) -> None:
        if not max_gap_s > 0:
            raise TrackingFileError(f'max_gap_s = {max_gap_s:g}: must be > 0 s')
        if displacement_of and point:
            raise TrackingFileError(f'point {point!r} and displacement_of {displacement_of!r}: give one (positions '
                                    f'of a point, or displacements of it)')
        recording = read_tracking(path, fmt, length_unit=length_unit, angle_unit=angle_unit, frame=frame,
                                  point=point or displacement_of, orientation_probe=orientation_probe,
                                  probe_rate_hz=probe_rate_hz)
        if displacement_of and not recording.has_pose:
            raise TrackingFileError(f'{recording.source}: a displacement reading applies to pose files (CSV, '
                                    f'ArtiSynth probes), not to markers')
        if displacement_of and recording.point != displacement_of:
            raise TrackingFileError(f'{recording.source}: the file says its positions are of {recording.point!r}; '
                                    f'displacement_of {displacement_of!r} contradicts it')
        reference = posture(reference_posture, model.config)
        transform = transform_from_values(tracker_to_skull) if tracker_to_skull else None
        registration, report = registration_for(
            recording, reference, tracker_to_skull=transform, static_trial_s=static_trial_s,
            marker_body_coordinates=marker_body_coordinates, skull_marker_coordinates=skull_marker_coordinates)
        #: What the registration was made of, and its residual.
        self.registration: RegistrationReport = report
        self.recording = recording
        self.poses: RecordedPoses = recording_poses(
            recording, model, registration,
            displacement_from=RigidTransform(reference.R, reference.p_m) if displacement_of else None)
        self.stamps_ns = np.round((self.poses.times_s - self.poses.times_s[0]) * 1e9).astype(np.int64)
        valid = np.flatnonzero(~self.poses.dropout)
        if len(valid) == 0:
            raise TrackingFileError(f'{recording.source}: no sample has a pose (all {recording.n} are dropouts)')
        self._last_valid = int(valid[-1])
        #: Gaps (runs of dropouts before a sample with a pose) and the longest one, s.
        self.gaps, self.longest_gap_s = _check_gaps(recording.source, self.stamps_ns, valid, max_gap_s)
        self._next = 0
        #: Samples sent and samples skipped (no pose).
        self.sent = self.dropouts = 0

    @property
    def done(self) -> bool:
        """True once every sample is out (sent or counted as a dropout)."""
        return self._next >= len(self.stamps_ns)

    @property
    def last_stamp_ns(self) -> int:
        """Stamp of the last sample with a pose, ns (dropouts after it carry nothing to stream)."""
        return int(self.stamps_ns[self._last_valid])

    def report(self) -> dict[str, object]:
        """The replay's summary: samples, sent, dropouts, gaps, rate, mean fit residual and the registration."""
        return {'samples': len(self.stamps_ns), 'sent': self.sent, 'dropouts': self.dropouts, 'gaps': self.gaps,
                'longest_gap_s': self.longest_gap_s, 'rate_hz': self.recording.rate_hz,
                'mean_fit_residual_m': self.mean_residual_m, **self.registration.as_dict()}

    @property
    def mean_residual_m(self) -> float:
        """Mean marker-fit residual of the samples with a pose, m (0 for pose files)."""
        valid = ~self.poses.dropout
        return float(self.poses.residual_m[valid].mean()) if valid.any() else float('nan')

    def due(self, until_ns: int, *, through_gaps: bool = False) -> Iterator[tuple[int, Array | None, Array | None,
                                                                                 float]]:
        """The samples stamped up to ``until_ns`` not handed out yet: ``(t_ns, R, p_m, residual_m)``.

        A dropout comes as ``(t_ns, None, None, nan)`` and is counted; the others count as sent.
        With ``through_gaps`` (lock-step), a dropout due brings the samples up to the next one with
        a pose with it. The dropouts after the last pose come with it.
        """
        poses = self.poses
        n = len(self.stamps_ns)
        while self._next < n and (self.stamps_ns[self._next] <= until_ns or self._next > self._last_valid
                                  or (through_gaps and self._next > 0 and poses.dropout[self._next - 1])):
            k = self._next
            self._next += 1
            if poses.dropout[k]:
                self.dropouts += 1
                yield int(self.stamps_ns[k]), None, None, float('nan')
                continue
            self.sent += 1
            yield int(self.stamps_ns[k]), poses.R[k], poses.p_m[k], float(poses.residual_m[k])


def _check_gaps(where: str, stamps_ns: NDArray[np.int64], valid: NDArray[np.intp],
                max_gap_s: float) -> tuple[int, float]:
    """Number of gaps and the longest, s; TrackingFileError naming a gap longer than ``max_gap_s``."""
    before = np.concatenate(([-1], valid[:-1]))  # the sample with a pose before each one (-1: the start)
    missing = valid - before - 1  # dropouts in between
    start_ns = np.where(before >= 0, stamps_ns[np.maximum(before, 0)], 0)
    spans_s = np.where(missing > 0, (stamps_ns[valid] - start_ns) * 1e-9, 0.0)
    worst = int(np.argmax(spans_s))
    if spans_s[worst] > max_gap_s:
        raise TrackingFileError(f'{where}: {missing[worst]} dropouts in a row: no pose from t = '
                                f'{start_ns[worst] * 1e-9:.3f} s to t = {stamps_ns[valid[worst]] * 1e-9:.3f} s, a gap '
                                f'of {spans_s[worst]:.3f} s, longer than max_gap_s = {max_gap_s:g} s (--max-gap-s, '
                                f'the mocap_source parameter max_gap_s; allowed > 0)')
    return int((missing > 0).sum()), float(spans_s[worst])
