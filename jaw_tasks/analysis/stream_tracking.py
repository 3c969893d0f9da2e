"""Tracking errors of a run whose targets came as a sampled stream at their own rate.

The recorded ``/jaw/target_pose`` samples (any rate, any gaps) are read back into a
:class:`~jaw_tasks.core.target_stream.TargetStream` and interpolated at each recorded state's time,
so every step has a target to compare with, whatever the stream's rate. A bag that lacks samples the
controller used (the recorder matched the stream late) is refused: its errors would be measured
against the wrong target (:func:`check_targets_recorded`).
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from jaw_sim.model import JawModel
from jaw_tasks.bag.reader import BagContents
from jaw_tasks.core.errors import BagError
from jaw_tasks.core.target_stream import TargetStream
from jaw_tasks.wire.diagnostics import diagnostics_from_cdr
from jaw_tasks.wire.messages import DIAGNOSTICS, STATE, TARGET_POSE, pose_from_cdr, state_from_cdr

Array = NDArray[np.float64]


class StreamTracking(NamedTuple):
    """Per recorded state: time (s), incisor and its interpolated target (m), the distance (m)."""

    t_s: Array
    incisor_m: Array
    target_incisor_m: Array
    error_m: Array
    samples: int


def stream_tracking(contents: BagContents, model: JawModel, point: str = 'lower_incisor',
                    delay_s: float = 0.0) -> StreamTracking:
    """Incisor tracking errors of the states in ``contents`` against the recorded target stream.

    ``point`` is the body point interpolated between samples (as the controller's ``stream.point``);
    ``delay_s`` the delay the controller read the stream with (``stream_delay_s`` in its
    diagnostics), s: each state is compared with the stream that much earlier, as it was tracked.

    Raises
    ------
    BagError
        No state or no target sample in the bag, or it lacks samples the controller used.
    """
    incisor_b = model.body_points_m[model.point_index('lower_incisor')]
    stream = TargetStream(horizon_s=1.0, delay_s=delay_s, point_m=model.body_points_m[model.point_index(point)])
    samples = sorted((pose_from_cdr(r.data) for r in contents.records.get(TARGET_POSE, ())), key=lambda s: s[0])
    for t_ns, R, p in samples:
        stream.add(t_ns * 1e-9, R, p)
    states = sorted((state_from_cdr(r.data, model.com_body_m) for r in contents.records.get(STATE, ())),
                    key=lambda s: s[0])
    if not samples or not states:
        raise BagError(f'{contents.path}: {len(states)} states and {len(samples)} target samples; need both')
    check_targets_recorded(contents, samples[0][0])
    t = np.array([t_ns * 1e-9 for t_ns, _ in states])
    incisor = np.array([s.point_m(incisor_b, model.com_body_m) for _, s in states])
    target = np.array([pose.R @ incisor_b + pose.p_m for pose in (stream.pose_at(ti) for ti in t)])
    return StreamTracking(t, incisor, target, np.linalg.norm(incisor - target, axis=1), len(samples))


def check_targets_recorded(contents: BagContents, first_sample_ns: int) -> None:
    """Refuse a bag whose controller held a target sample older than the first recorded one.

    ``first_sample_ns`` is the earliest ``/jaw/target_pose`` stamp in the bag (ns). Each answer's
    diagnostics bound the oldest sample the controller held at its step ``t``: the newest one is
    stamped ``t - sample_age_s``, and a ``stream_event`` other than ``before_first`` means it held
    one stamped at or before ``t``.

    Raises
    ------
    BagError
        Naming the first such step, the stamp the controller held and the first recorded one.
    """
    for record in contents.records.get(DIAGNOSTICS, ()):
        d = diagnostics_from_cdr(record.data)
        age_s = float(d.values.get('sample_age_s', 'nan'))
        held_ns = min(d.t_ns - round(age_s * 1e9) if np.isfinite(age_s) else d.t_ns,
                      d.t_ns if d.values.get('stream_event', 'before_first') != 'before_first' else d.t_ns + 2**62)
        if held_ns < first_sample_ns - _STAMP_TOLERANCE_NS:
            raise BagError(f'{contents.path}: the controller answered the step at t = {d.t_ns * 1e-9:.4f} s holding '
                           f'a target sample stamped at or before {held_ns * 1e-9:.4f} s, but the first one recorded '
                           f'on {TARGET_POSE} is stamped {first_sample_ns * 1e-9:.4f} s: the recording lacks the '
                           'samples before it, and tracking errors against it would be wrong')


#: Rounding of the ``repr`` of a sample age in the diagnostics (s -> ns), well under a stamp's spacing.
_STAMP_TOLERANCE_NS = 1000
