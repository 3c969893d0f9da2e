"""Rebuild a run's :class:`~jaw_tasks.core.timeseries.TimeSeries` from a recorded bag.

The bag is read as the ROS graph records it (topics and conventions of
:mod:`jaw_tasks.wire.messages`, whose raw-CDR decoders read the messages; those used are
:data:`TOPICS`). Row ``i`` is the step that starts at ``t_i``: the stamps of ``/jaw/activations``
define the rows, and every other topic is matched to them by header stamp (nearest stamp within
half a step):

* at ``t_i``: ``/jaw/state`` (pose, twist), ``/jaw/muscles`` (length, tension),
  ``/jaw/constraint_forces``, ``/jaw/target_pose`` (the target at ``t_i``),
  ``/jaw/inverse/diagnostics``;
* a run whose controller tracked a sampled stream (``target_stream``: its diagnostics carry
  ``stream_event``) has targets at their own rate: ``/jaw/target_pose`` is then interpolated at each
  step on SE(3) about the incisor (:class:`~jaw_tasks.core.target_stream.TargetStream`, the
  controller's default ``stream.point``), as the controller read it;
* ``late``: 1 at the steps marked on ``/jaw/simulator/late_steps`` (real time: the step applied the
  previous activations, not the row's; the topic is empty or absent in lock-step and in older
  bags: 0);
* at ``t_i + h``: ``/jaw/target_constraint_forces`` (the target for the end of step ``i``). Only a
  run with a bite plane among its constraints has force targets; without one the topic may be
  absent, and the target forces are 0 as in the library's series.

The QP status is the diagnostics' message, the other controller columns their values
(:data:`DIAGNOSTIC_COLUMNS`; a step whose solve failed has none: NaN).

The incisor (actual and target) is the model's ``lower_incisor`` body point moved by the
recorded pose. The bag does not carry the active part of the muscle tension nor the scar force:
given the run's model they are evaluated at the recorded states, otherwise those columns
(``muscle_active_N``, ``scar_force_N``) are NaN.
"""
from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from jaw_sim.evaluation import Evaluator
from jaw_sim.model import BITE_PLANES, JawModel, build_model
from jaw_tasks.analysis.stream_tracking import check_targets_recorded
from jaw_tasks.bag.reader import BagContents, read_bag
from jaw_tasks.core.errors import BagError, TaskError
from jaw_tasks.core.target_stream import TargetStream
from jaw_tasks.core.timeseries import TimeSeries
from jaw_tasks.wire.diagnostics import diagnostics_from_cdr
from jaw_tasks.wire.messages import (
    ACTIVATIONS,
    CONSTRAINT_FORCES,
    DIAGNOSTICS,
    MUSCLES,
    SIM_LATE_STEPS,
    STATE,
    TARGET_FORCES,
    TARGET_POSE,
    JointStateData,
    joint_state_from_cdr,
    late_step_from_cdr,
    pose_from_cdr,
    quaternion_xyzw,
    state_from_cdr,
)

Array = NDArray[np.float64]
T = TypeVar('T')

TOPICS = (STATE, MUSCLES, CONSTRAINT_FORCES, TARGET_POSE, TARGET_FORCES, ACTIVATIONS, DIAGNOSTICS, SIM_LATE_STEPS)
"""Topics a run's series is rebuilt from (``/clock`` and ``/jaw/markers`` are not needed)."""

#: Numeric time-series columns read from the controller diagnostics' values (same key names).
DIAGNOSTIC_COLUMNS = ('qp_iterations', 'qp_solve_time_s', 'compute_time_s', 'held',
                      'position_error_m', 'orientation_error_rad')
#: With a zero centre of mass, a decoded state's ``com_m`` is the body-frame origin ``p`` itself.
_ORIGIN = np.zeros(3)


def incisor_body_point_m() -> Array:
    """The model's lower mid-incisor point in body coordinates, m."""
    model = build_model()
    return model.body_points_m[model.point_index('lower_incisor')]


def _decode(contents: BagContents, topic: str, decode: Callable[[bytes], T],
            stamp: Callable[[T], int]) -> tuple[list[T], NDArray[np.int64]]:
    """Every message of ``topic`` decoded, in stamp order, and the stamps (ns)."""
    contents.topic(topic)  # BagError naming the bag if the topic is missing
    decoded = []
    for index, record in enumerate(contents.records[topic]):
        try:
            decoded.append(decode(record.data))
        except TaskError as err:  # CdrError: bytes that are not this message
            raise BagError(f'{contents.path}: message {index} on {topic} does not decode: {err}') from err
    decoded.sort(key=stamp)
    return decoded, np.array([stamp(m) for m in decoded], dtype=np.int64)


def series_from_bag(bag: Path | str | BagContents, model: JawModel | None = None, h_s: float | None = None, *,
                    complete_steps_only: bool = False) -> TimeSeries:
    """The time series of the run recorded in ``bag`` (see the module docstring for the alignment).

    Parameters
    ----------
    bag : Path, str or BagContents
        A bag folder or ``.mcap`` file, or a bag already read with :func:`read_bag`.
    model : JawModel, optional
        The simulated patient of the run; if given, the active muscle tension and the scar
        force are evaluated at the recorded states (otherwise NaN).
    h_s : float, optional
        Time step, s (default: the median spacing of the ``/jaw/activations`` stamps).
    complete_steps_only : bool
        Leave out the steps that lack a message (e.g. the last steps of a run that was killed,
        read with ``allow_truncated=True``) instead of raising.

    Raises
    ------
    BagError
        The bag cannot be read (truncated, corrupt: the message names the file), a topic is
        missing, a message does not decode, names change between messages, a step has no
        matching message (with ``complete_steps_only``: no step is complete), or the recorded
        names differ from ``model``'s.
    """
    contents = bag if isinstance(bag, BagContents) else read_bag(bag)
    path = contents.path
    activations, rows_ns = _decode(contents, ACTIVATIONS, joint_state_from_cdr, _joint_stamp)
    if len(rows_ns) == 0:
        raise BagError(f'{path}: no messages on {ACTIVATIONS}: no step was recorded')
    if h_s is None and len(rows_ns) < 2:
        raise BagError(f'{path}: {len(rows_ns)} message on {ACTIVATIONS}; the step needs at least 2')
    h_ns = round(h_s * 1e9) if h_s is not None else int(np.median(np.diff(rows_ns)))
    if h_ns <= 0 or (np.diff(rows_ns) <= 0).any():  # (sorted: only repeated stamps)
        repeated = len(rows_ns) - len(np.unique(rows_ns))
        raise BagError(f'{path}: {ACTIVATIONS} stamps do not increase ({repeated} of {len(rows_ns)} repeated: '
                       'two controllers answered, e.g. two graphs in one ROS domain)')

    complete = np.ones(len(rows_ns), dtype=bool)
    matched: dict[str, tuple[list[Any], NDArray[np.intp]]] = {}
    sources: list[tuple[str, Callable[[bytes], Any], Callable[[Any], int], int]] = [
        (STATE, lambda data: (data, *state_from_cdr(data, _ORIGIN)), lambda m: m[1], 0),
        (MUSCLES, joint_state_from_cdr, _joint_stamp, 0), (CONSTRAINT_FORCES, joint_state_from_cdr, _joint_stamp, 0),
        (TARGET_POSE, pose_from_cdr, lambda m: m[0], 0), (DIAGNOSTICS, diagnostics_from_cdr, lambda m: m.t_ns, 0)]
    if contents.records.get(TARGET_FORCES):  # none without a bite plane
        sources.append((TARGET_FORCES, joint_state_from_cdr, _joint_stamp, h_ns))
    streamed = _streamed_targets(contents)
    for topic, decode, stamp, offset_ns in sources:
        messages, stamps = _decode(contents, topic, decode, stamp)
        if topic == TARGET_POSE and streamed:
            if messages:
                check_targets_recorded(contents, min(t for t, _, _ in messages))
            messages, stamps = _interpolated_targets(messages, rows_ns)
        pick, missing = _nearest(stamps, rows_ns + offset_ns, h_ns)
        if missing.any() and not complete_steps_only:
            k = int(np.argmax(missing))
            raise BagError(f'{path}: no message on {topic} at t = {(rows_ns[k] + offset_ns) / 1e9:.6f} s '
                           f'(step {k} of {len(rows_ns)}; {int(missing.sum())} steps unmatched)')
        complete &= ~missing
        matched[topic] = messages, pick
    if not complete.any():
        raise BagError(f'{path}: none of the {len(rows_ns)} recorded steps has all its messages')
    rows_ns = rows_ns[complete]
    activations = [m for m, ok in zip(activations, complete) if ok]
    states, muscles, constraints, targets, diagnostics, *target_forces = (
        [messages[k] for k in pick[complete]] for messages, pick in matched.values())
    activation_names = _names(path, ACTIVATIONS, activations)
    line_names = _names(path, MUSCLES, muscles)
    constraint_names = _names(path, CONSTRAINT_FORCES, constraints)
    if not target_forces and any(name in BITE_PLANES for name in constraint_names):
        raise BagError(f'{path}: no messages on {TARGET_FORCES}, but a bite plane is among the constraints '
                       f'of {CONSTRAINT_FORCES}: the controller waits for a force target every step')

    b = incisor_body_point_m()
    R = [s.R for _, _, s in states]
    p_m = np.array([s.com_m for _, _, s in states])  # the body origin (see _ORIGIN)
    target_R = [R_t for _, R_t, _ in targets]
    target_p_m = np.array([p for _, _, p in targets])
    n = len(rows_ns)
    series = TimeSeries(activation_names, line_names, constraint_names)
    series.columns = {
        't_s': rows_ns / 1e9,
        'p_m': p_m, 'quaternion': np.array([quaternion_xyzw(r) for r in R]),
        'twist': np.array([s.twist for _, _, s in states]),
        'incisor_m': np.array([r @ b for r in R]) + p_m,
        'target_p_m': target_p_m, 'target_quaternion': np.array([quaternion_xyzw(r) for r in target_R]),
        'target_incisor_m': np.array([r @ b for r in target_R]) + target_p_m,
        'activation': np.array([m.position for m in activations]),
        'muscle_length_m': np.array([m.position for m in muscles]),
        'muscle_tension_N': np.array([m.effort for m in muscles]),
        'muscle_active_N': np.full((n, len(line_names)), np.nan),
        'constraint_force_N': np.array([m.effort for m in constraints]),
        'target_force_N': _target_forces(path, target_forces[0] if target_forces else [], n, constraint_names),
        'scar_force_N': np.full((n, 3), np.nan),
    }
    if model is not None:
        series.columns['muscle_active_N'], series.columns['scar_force_N'] = _evaluated_forces(
            path, model, [data for data, _, _ in states], h_ns / 1e9, series)
    for column in DIAGNOSTIC_COLUMNS:
        series.columns[column] = np.array([float(d.values.get(column, 'nan')) for d in diagnostics])
    series.columns['late'] = _late_steps(contents, rows_ns, h_ns)
    series.qp_status = [d.message for d in diagnostics]
    return series


def series_cut_at_end(bag: Path | str | BagContents, model: JawModel | None = None) -> tuple[TimeSeries, int]:
    """The series of ``bag`` and how many of its last recorded steps were left out for lacking a message.

    A run stopped in the middle of a step (killed, its bag repaired) records that step's
    activations but not all of its state, muscles or diagnostics. Such steps at the end are left
    out and counted; a step without all its messages anywhere else is an error, as in
    :func:`series_from_bag`.

    Raises
    ------
    BagError
        As :func:`series_from_bag`, also for a step lacking a message before the last complete one.
    """
    contents = bag if isinstance(bag, BagContents) else read_bag(bag)
    try:
        return series_from_bag(contents, model), 0
    except BagError as strict:
        series = series_from_bag(contents, model, complete_steps_only=True)
        _, rows_ns = _decode(contents, ACTIVATIONS, joint_state_from_cdr, _joint_stamp)
        if not np.array_equal(np.round(series['t_s'] * 1e9).astype(np.int64), rows_ns[:series.n]):
            raise strict from None  # a gap inside the run, not a cut at its end
        return series, len(rows_ns) - series.n


def _late_steps(contents: BagContents, rows_ns: NDArray[np.int64], h_ns: int) -> Array:
    """Per row: 1.0 if a ``/jaw/simulator/late_steps`` message marks the step, else 0.0.

    A late step whose state the controller never answered has no row (rows are answers); its mark
    stays in the bag (:func:`late_step_marks`).
    """
    late = np.zeros(len(rows_ns))
    marks, _ = late_step_marks(contents)
    if not len(marks):
        return late
    pick, missing = _nearest(rows_ns, marks, h_ns)
    late[pick[~missing]] = 1.0
    return late


def late_step_marks(contents: BagContents) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """The late steps marked on ``/jaw/simulator/late_steps``, in time order (none: empty arrays).

    Returns
    -------
    step_ns : (k,) int64
        Each late step's start time, ns.
    held_ns : (k,) int64
        Stamp of the activations it applied instead (the answer to an earlier state), ns.
    """
    marks = sorted(late_step_from_cdr(r.data) for r in contents.records.get(SIM_LATE_STEPS, ()))
    pairs = np.array(marks, dtype=np.int64).reshape(-1, 2)
    return pairs[:, 0].copy(), pairs[:, 1].copy()


def _streamed_targets(contents: BagContents) -> bool:
    """True if the controller tracked a sampled target stream (its first diagnostics say ``stream_event``)."""
    records = contents.records.get(DIAGNOSTICS, ())
    return bool(records) and 'stream_event' in diagnostics_from_cdr(records[0].data).values


def _interpolated_targets(samples: list[tuple[int, Array, Array]],
                          rows_ns: NDArray[np.int64]) -> tuple[list[tuple[int, Array, Array]], NDArray[np.int64]]:
    """The target samples (any rate) interpolated at each row's time, as ``pose_from_cdr`` tuples."""
    stream = TargetStream(horizon_s=0.0, point_m=incisor_body_point_m())
    for t_ns, R, p in samples:
        stream.add(t_ns * 1e-9, R, p)
    if not len(stream):
        return [], np.zeros(0, dtype=np.int64)
    poses = [stream.pose_at(t * 1e-9) for t in rows_ns]
    return [(int(t), pose.R, pose.p_m) for t, pose in zip(rows_ns, poses)], rows_ns.copy()


def _joint_stamp(msg: JointStateData) -> int:
    return msg.t_ns


def _evaluated_forces(path: Path, model: JawModel, states: list[bytes], h_s: float,
                      series: TimeSeries) -> tuple[Array, Array]:
    """Active muscle tension (N, rows x lines) and scar force (N, rows x 3) at the recorded states."""
    if (model.line_names, model.activation_names, model.constraint_names) != (
            series.line_names, series.activation_names, series.constraint_names):
        raise BagError(f'{path}: recorded muscles, activations and constraints {list(series.line_names)}, '
                       f'{list(series.activation_names)}, {list(series.constraint_names)} are not those of the model')
    evaluator = Evaluator(model)
    active, scar = [], []
    for data, a in zip(states, series['activation']):
        ev = evaluator.evaluate(state_from_cdr(data, model.com_body_m)[1], h_s)
        active.append((model.activation_map @ a) * ev.unit_active_N)
        scar.append(np.array(ev.scar_force_N))  # a view of the evaluator's buffer
    return np.array(active), np.array(scar)


def _nearest(stamps: NDArray[np.int64], times_ns: NDArray[np.int64],
             h_ns: int) -> tuple[NDArray[np.intp], NDArray[np.bool_]]:
    """Index of the stamp nearest to each of ``times_ns``, and where it is more than half a step off."""
    if len(stamps) == 0:
        return np.zeros(len(times_ns), dtype=np.intp), np.ones(len(times_ns), dtype=bool)
    right = np.clip(np.searchsorted(stamps, times_ns), 0, len(stamps) - 1)
    left = np.maximum(right - 1, 0)
    pick = np.where(np.abs(stamps[left] - times_ns) <= np.abs(stamps[right] - times_ns), left, right)
    return pick, np.abs(stamps[pick] - times_ns) > h_ns // 2


def _names(path: Path, topic: str, messages: list[JointStateData]) -> tuple[str, ...]:
    """The ``name`` list shared by all JointState messages of a topic."""
    names = tuple(messages[0].names)
    for m in messages:
        if tuple(m.names) != names:
            raise BagError(f'{path}: names on {topic} change from {list(names)} to {m.names} '
                           f'at t = {m.t_ns / 1e9:.6f} s')
    return names


def _target_forces(path: Path, messages: list[JointStateData], n: int, constraint_names: tuple[str, ...]) -> Array:
    """Target force per constraint (N, ``n`` rows x constraints); constraints without a target get 0.

    ``messages`` is empty (all zeros) for a run without force targets, else one message per row.
    """
    out = np.zeros((n, len(constraint_names)))
    for i, m in enumerate(messages):
        for name, force in zip(m.names, m.effort):
            if name not in constraint_names:
                raise BagError(f'{path}: target force for {name!r}, which is not among the '
                               f'recorded constraints {list(constraint_names)}')
            out[i, constraint_names.index(name)] = force
    return out
