"""Replay a recorded run: republish its topics as ``ros2 bag play`` would, or re-simulate it open loop.

:func:`replay` publishes every message of every recorded topic as the raw CDR bytes stored in
the bag, in log-time order and paced by the log times (divided by ``rate``), on publishers
created with the QoS the recording offered (:func:`qos_from_recorded`). It runs its own rclpy
context, with the loopback-only DDS defaults of :func:`jaw_tasks.ros.env.apply_loopback_defaults`
set before rclpy starts.

:func:`open_loop` needs no ROS graph: it feeds only the recorded activations to a fresh
:class:`jaw_sim.simulator.Simulator` started at the recorded initial state and measures how far
the incisor strays from the recorded motion (the simulator is deterministic, so a faithful
recording gives round-off only).
"""
from __future__ import annotations

import dataclasses
import heapq
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import yaml

from jaw_sim.model import BITE_PLANES, ModelConfig, build_model
from jaw_sim.simulator import Simulator
from jaw_tasks.analysis.series import late_step_marks, series_from_bag
from jaw_tasks.bag.reader import BagContents, read_bag
from jaw_tasks.core.errors import BagError, InputError, TaskError
from jaw_tasks.core.timeseries import TimeSeries
from jaw_tasks.ros.env import apply_loopback_defaults
from jaw_tasks.ros.message_types import message_class
from jaw_tasks.wire.messages import STATE, state_from_cdr

#: History depth of a replay publisher whose recorded history is unknown (rosbag2's default).
DEFAULT_DEPTH = 10
#: How long to wait for subscribers to match, and for reliable messages to be acknowledged, s.
MATCH_TIMEOUT_S = 10.0
ACK_TIMEOUT_S = 5.0
_INFINITE_SEC = 9223372036


class ReplayResult(NamedTuple):
    """What a replay published."""

    messages: int
    topics: int
    bag_duration_s: float
    wall_time_s: float


class OpenLoopResult(NamedTuple):
    """Largest incisor deviation of an open-loop re-simulation from the recorded motion."""

    max_deviation_m: float
    at_t_s: float
    n_steps: int


def qos_from_recorded(profiles_yaml: str) -> Any:
    """The ``rclpy.qos.QoSProfile`` a replay offers for a topic recorded with ``profiles_yaml``.

    Like rosbag2's player: the recorded policies when every recorded publisher agrees, otherwise
    the more permissive one (best effort, volatile); history keep-last with the recorded depth, or
    :data:`DEFAULT_DEPTH` when discovery did not tell it. Finite deadline, lifespan and
    liveliness lease are kept.

    Raises
    ------
    BagError
        The text is not a YAML list of QoS mappings.
    """
    from rclpy.duration import Duration  # noqa: PLC0415 - rclpy after the DDS environment is set
    from rclpy.qos import (  # noqa: PLC0415 - rclpy after the DDS environment is set
        DurabilityPolicy,
        HistoryPolicy,
        LivelinessPolicy,
        QoSProfile,
        ReliabilityPolicy,
    )

    try:
        profiles = yaml.safe_load(profiles_yaml) or []
    except yaml.YAMLError as err:
        raise BagError(f'recorded QoS is not YAML: {err}') from err
    if not isinstance(profiles, list) or not all(isinstance(p, dict) for p in profiles):
        raise BagError(f'recorded QoS is not a list of profiles: {profiles_yaml!r}')

    def agreed(key: str, fallback: str) -> str:
        values = {str(p.get(key, fallback)) for p in profiles}
        return values.pop() if len(values) == 1 else fallback

    kwargs: dict[str, Any] = {
        'reliability': ReliabilityPolicy.RELIABLE if agreed('reliability', 'best_effort') == 'reliable'
        else ReliabilityPolicy.BEST_EFFORT,
        'durability': DurabilityPolicy.TRANSIENT_LOCAL if agreed('durability', 'volatile') == 'transient_local'
        else DurabilityPolicy.VOLATILE,
    }
    if agreed('history', 'unknown') == 'keep_all':
        kwargs['history'] = HistoryPolicy.KEEP_ALL
    else:
        depths = [int(p.get('depth', 0)) for p in profiles]
        kwargs['history'] = HistoryPolicy.KEEP_LAST
        kwargs['depth'] = max(depths) if depths and max(depths) > 0 else DEFAULT_DEPTH
    if agreed('liveliness', 'automatic') == 'manual_by_topic':
        kwargs['liveliness'] = LivelinessPolicy.MANUAL_BY_TOPIC
    for key in ('deadline', 'lifespan', 'liveliness_lease_duration'):
        durations = {(int(p[key]['sec']), int(p[key]['nsec'])) for p in profiles if isinstance(p.get(key), dict)}
        if len(durations) == 1 and (sec_nsec := durations.pop())[0] < _INFINITE_SEC and any(sec_nsec):
            kwargs[key] = Duration(seconds=sec_nsec[0], nanoseconds=sec_nsec[1])
    return QoSProfile(**kwargs)


def _schedule(contents: BagContents, topics: Sequence[str]) -> list[tuple[int, int, str, bytes]]:
    """All messages of ``topics`` as (log time ns, file index, topic, bytes), in log-time order."""
    streams = [[(r.log_time_ns, k, topic, r.data) for k, r in enumerate(contents.records[topic])]
               for topic in topics]
    return list(heapq.merge(*streams))


def replay(bag: Path | str | BagContents, rate: float = 1.0, *, wait_for_subscribers: int = 0,
           delay_s: float = 0.0, topics: Sequence[str] | None = None, match_timeout_s: float = MATCH_TIMEOUT_S,
           progress: Callable[[int, int], None] | None = None) -> ReplayResult:
    """Republish the recorded topics with their original timing (scaled by ``rate``) and raw bytes.

    Parameters
    ----------
    bag : Path, str or BagContents
        The bag (folder or ``.mcap``), or one already read.
    rate : float
        Playback speed factor: 2 plays twice as fast.
    wait_for_subscribers : int
        Before the first message, wait until every publisher has matched this many subscriptions.
    delay_s : float
        Then wait this long (wall time, s) before the first message. A publisher matches a
        subscription before the subscription has matched it back; what is sent in between is
        lost to a volatile subscription, and to a transient-local one once the publisher's
        history (the recorded depth) has moved on, so give slow subscribers time.
    topics : sequence of str, optional
        Only these topics (default: all).
    match_timeout_s : float
        How long to wait for the subscribers, s.
    progress : callable, optional
        Called as ``progress(published, total)`` after each message.

    Raises
    ------
    TaskError
        ``rate`` not positive, an unknown topic, or subscribers that did not match in time;
        BagError (a TaskError) if the bag cannot be read.
    """
    if not rate > 0:
        raise InputError(f'--rate: must be a positive number, got {rate!r}')
    if not delay_s >= 0:
        raise InputError(f'--delay-s: must be a number >= 0, got {delay_s!r}')
    contents = bag if isinstance(bag, BagContents) else read_bag(bag)
    names = [t.name for t in contents.topics] if topics is None else list(topics)
    for name in names:
        contents.topic(name)  # BagError naming the bag and its topics if unknown
    schedule = _schedule(contents, names)
    apply_loopback_defaults()
    import rclpy  # noqa: PLC0415 - after the environment is set

    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = rclpy.create_node('jaw_replay', context=context)
        publishers = {name: node.create_publisher(message_class(contents.topic(name).type_name), name,
                                                  qos_from_recorded(contents.topic(name).offered_qos_profiles))
                      for name in names}
        if wait_for_subscribers > 0:
            _wait_for_matches(publishers, wait_for_subscribers, match_timeout_s)
        time.sleep(delay_s)
        started = time.perf_counter()
        first_ns = schedule[0][0] if schedule else 0
        for k, (log_ns, _, topic, data) in enumerate(schedule):
            delay = started + (log_ns - first_ns) / 1e9 / rate - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
            publishers[topic].publish(data)
            if progress is not None:
                progress(k + 1, len(schedule))
        wall = time.perf_counter() - started
        from rclpy.duration import Duration  # noqa: PLC0415
        for publisher in publishers.values():
            publisher.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT_S))
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
    duration_s = (schedule[-1][0] - first_ns) / 1e9 if schedule else 0.0
    return ReplayResult(len(schedule), len(names), duration_s, wall)


def _wait_for_matches(publishers: dict[str, Any], count: int, timeout_s: float) -> None:
    """Wait until every publisher has ``count`` matched subscriptions; TaskError naming those without."""
    deadline = time.monotonic() + timeout_s
    while True:
        missing = [name for name, p in publishers.items() if p.get_subscription_count() < count]
        if not missing:
            return
        if time.monotonic() > deadline:
            raise TaskError(f'replay: fewer than {count} subscriber(s) after {timeout_s:g} s on {missing}')
        time.sleep(0.01)


def applied_activations(series: TimeSeries, contents: BagContents) -> np.ndarray:
    """The activations the simulator applied per row: the row's own, or at a late step the answer it held.

    The late-step marks of the bag (:func:`jaw_tasks.analysis.series.late_step_marks`) name, per
    late step, the stamp of the answer it applied; that answer is the row with that stamp.

    Raises
    ------
    BagError
        A late step held an answer that is not in the series.
    """
    recorded = series['activation']
    applied = recorded.copy()
    rows_ns = np.round(series['t_s'] * 1e9).astype(np.int64)
    row_of = {int(t): i for i, t in enumerate(rows_ns)}
    for step_ns, held_ns in zip(*late_step_marks(contents)):
        if int(step_ns) not in row_of:
            continue  # a step whose state was never answered has no row
        if int(held_ns) not in row_of:
            raise BagError(f'{contents.path}: the late step at t = {step_ns / 1e9:.6f} s held the answer stamped '
                           f'{held_ns / 1e9:.6f} s, which is not in the bag')
        applied[row_of[int(step_ns)]] = recorded[row_of[int(held_ns)]]
    return applied


def open_loop(bag: Path | str | BagContents, model_config: ModelConfig | None = None) -> OpenLoopResult:
    """Re-simulate the run from its recorded initial state with only its recorded activations.

    Parameters
    ----------
    bag : Path, str or BagContents
        The recorded run.
    model_config : ModelConfig, optional
        The simulated patient (default: the default model); the bite plane is added when the bag
        records one.

    Returns
    -------
    OpenLoopResult
        The largest distance between the re-simulated and the recorded incisor at the start of
        each step (m), when it happened, and the number of steps.

    Raises
    ------
    TaskError
        The recorded names do not fit the model; BagError if the bag cannot be read or its first
        state is not at its first step.

    Notes
    -----
    The start is the state the first ``/jaw/state`` message decodes to. A late step (the
    bag's marks, real time) applied the answer it held, and is replayed with it
    (:func:`applied_activations`). A movement replays to
    round-off whatever the start's rounding (~1e-13 m). A unilateral clench is unstable open loop:
    a 1e-16 change of the start grows about 1000-fold per 50 ms, to millimetres within 0.35 s, so
    it replays only if the simulator started from exactly that decoded state.
    """
    contents = bag if isinstance(bag, BagContents) else read_bag(bag)
    series = series_from_bag(contents)
    config = dataclasses.replace(model_config or ModelConfig(),
                                 bite_planes=tuple(n for n in series.constraint_names if n in BITE_PLANES))
    model = build_model(config)
    if model.constraint_names != series.constraint_names or model.activation_names != series.activation_names:
        raise TaskError(f'{contents.path}: recorded constraints {list(series.constraint_names)} and activations '
                        f'{list(series.activation_names)} do not match the model\'s')
    t0_ns, start = min((state_from_cdr(r.data, model.com_body_m) for r in contents.records[STATE]),
                       key=lambda stamped: stamped[0])
    if t0_ns != round(series['t_s'][0] * 1e9):
        raise BagError(f'{contents.path}: the first {STATE} (t = {t0_ns / 1e9:.6f} s) is not at the first step')
    h_s = round(float(np.median(np.diff(series['t_s']))) * 1e9) / 1e9
    sim = Simulator(model, h_s, start)
    deviation = np.array([np.linalg.norm(sim.step(a).incisor_m - recorded)
                          for a, recorded in zip(applied_activations(series, contents), series['incisor_m'])])
    k = int(np.argmax(deviation))
    return OpenLoopResult(float(deviation[k]), float(series['t_s'][k]), series.n)
