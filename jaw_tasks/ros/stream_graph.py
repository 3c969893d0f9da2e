"""Run the graph from a tracking file: ``mocap_source`` in place of ``task_streamer``.

:func:`run_stream_graph` starts the simulator, the controller (``target_stream: true``), the recorder
and a :class:`~jaw_tasks.ros.nodes.mocap_source.MocapSourceNode` in one process (one executor) or,
with ``processes``, as one process per node, the way ``ros2 run`` starts them (the launcher and
the CPU placement of :func:`jaw_tasks.ros.graph.run_processes`); it runs until the simulator has
covered the recording, and returns the counts and the tracking errors
(:func:`jaw_tasks.analysis.stream_tracking.stream_tracking`). Lock-step (default): the source is
paced on ``/clock``, the run is deterministic; real time: the source on the wall clock.
:func:`run_live_graph` is the real-time graph relaying a live driver.

Both modes read the outcome the same way, from the bag: how the run ended, its steps, late steps
and the controller's answer rate (:func:`jaw_tasks.analysis.run_ending.run_ending`), stream events
and sample ages from the controller's diagnostics, the source's counts from its ``summary()`` (in
process mode from its exit report). The bag is marked complete or incomplete with the reason
(:func:`jaw_tasks.bag.status.mark_bag`), and ``exit_status`` is 0 (complete), 1 (a node failed or
the controller stopped the run) or 130 (interrupted).
"""
from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from jaw_sim.model import build_model
from jaw_tasks.analysis.run_ending import RunEnding, run_ending
from jaw_tasks.analysis.stream_tracking import StreamTracking, stream_tracking
from jaw_tasks.bag.reader import BagContents, read_bag
from jaw_tasks.bag.status import mark_bag
from jaw_tasks.core.errors import TaskError
from jaw_tasks.core.loop import RunConfig
from jaw_tasks.core.outputs import COMPLETE, INCOMPLETE
from jaw_tasks.io.source import RecordedSource
from jaw_tasks.ros.env import (
    apply_loopback_defaults,
)
from jaw_tasks.ros.foxglove_relay import add_foxglove_view
from jaw_tasks.ros.graph import EXIT_INTERRUPTED, ProcessRun, run_processes
from jaw_tasks.ros.in_process import run_in_process
from jaw_tasks.ros.node_settings import MEASURED_DELAY, StreamSettings
from jaw_tasks.ros.parameters import parameter_overrides
from jaw_tasks.ros.stream_parameters import checked_monitor_limits
from jaw_tasks.wire import messages as m
from jaw_tasks.wire.diagnostics import diagnostics_from_cdr

#: /clock every this many steps (lock-step).
CLOCK_PERIOD_STEPS = 10


@dataclass(frozen=True)
class StreamGraphRun:
    """Outcome of :func:`run_stream_graph` / :func:`run_live_graph`.

    ``sample_age_s``: per answered step, the step's time minus the newest sample's stamp (the
    controller's view of the stream's latency; negative in lock-step, where the sample after the
    step is held). ``relayed_ages_s``: live, each driver sample's age on arrival at the relay
    (its transport latency). ``samples``/``sent`` live: samples relayed. ``compensated_steps``:
    answers given for a later step than their state's (latency compensation). ``ending``: how it
    ended, read from the bag (steps, late steps, stop, answer rate). ``exit_status``: 0 complete,
    1 failed or stopped, 130 interrupted (``interrupted_late``: a stop signal after the run had
    ended, whose bag is complete). ``delay_s``: the delay the controller read the stream with, s
    (the errors in ``tracking`` are against the stream read so). ``reason``: why the run is
    incomplete ('' if complete), as the bag's mark says it.
    ``source_report``: ``mocap_source``'s summary (gaps, registration and its residual; empty if it
    did not report).
    """

    bag_path: Path
    steps: int
    late_steps: int
    samples: int
    sent: int
    dropouts: int
    published: dict[str, int]
    recorded: dict[str, int]
    errors: tuple[str, ...]
    tracking: StreamTracking | None
    stream_events: dict[str, int]
    sample_age_s: tuple[float, ...]
    wall_time_s: float
    relayed_ages_s: tuple[float, ...] = ()
    compensated_steps: int = 0
    ending: RunEnding | None = None
    exit_status: int = 0
    interrupted_late: bool = False
    delay_s: float = 0.0
    reason: str = ''
    source_report: dict[str, Any] = field(default_factory=dict)


def run_stream_graph(path: str | Path, out_dir: str | Path, run_config: RunConfig | None = None, *,
                     on_start: Callable[[], None] | None = None, realtime: bool = False,
                     initial_posture: str = 'REST', point: str = 'lower_incisor',
                     read_options: dict[str, Any] | None = None, horizon_s: float = 0.03,
                     delay_s: float = MEASURED_DELAY, blend_s: float = StreamSettings.blend_s,
                     timeout_s: float = 120.0, processes: bool = False, pin_cpus: bool = True,
                     compensate_latency: bool = True, actuation_delay_steps: int = 0,
                     measure_latency: bool = False, monitor: str = 'stop',
                     monitor_limits: dict[str, float] | None = None,
                     rotation_weight_m: float = 0.0, realtime_wait_s: float = 1e-3,
                     foxglove_port: int | None = None) -> StreamGraphRun:
    """Stream the tracking file ``path`` through the graph; bag in ``out_dir/bag`` (must not exist).

    Parameters
    ----------
    on_start : callable, optional
        Called once every input is accepted, just before the graph starts (``out_dir`` exists then).
    realtime : bool
        Simulator on the wall clock and the source paced on it (default: lock-step on ``/clock``).
    point : str
        Body point interpolated and tracked (the controller's ``stream.point``).
    read_options : dict, optional
        ``format`` and the keyword options of :class:`~jaw_tasks.io.source.RecordedSource` (units,
        frame, point, registration, displacement reading, ``max_gap_s``), also ``mocap_source``'s parameters.
    horizon_s, delay_s, blend_s : float
        The controller's ``stream.horizon_s``, ``stream.delay_s`` (default -1: in real time one
        sample interval, measured from the stream; 0 in lock-step) and ``stream.blend_s`` (real time).
    processes : bool
        One process per node, as ``ros2 run`` starts them (default: one process).
    pin_cpus : bool
        Process mode: the CPU placement of :func:`jaw_tasks.ros.graph.run_graph` (``pin_cpus``),
        lock-step only as there (in real time the pair pinned to one CPU was late more often).
    compensate_latency : bool
        The controller's ``stream.compensate_latency`` (answer for the step the activations are
        applied at; :mod:`jaw_tasks.core.latency`).
    actuation_delay_steps : int
        Lock-step: a known delay between answer and application, steps (simulator and controller).
    measure_latency : bool
        Real time: the controller also compensates the lag it measures (``stream.measure_latency``).
    monitor : {'stop', 'hold', 'off'}
        The plausibility monitor's action (``stream.monitor``).
    monitor_limits : dict, optional
        Limits other than the defaults, by :class:`~jaw_tasks.core.plausibility.PlausibilityLimits`
        field (``max_condyle_shift_m``: m, ...; the controller's ``stream.monitor_<name>``).
    rotation_weight_m : float
        Rotation against translation in the frame target, m/rad (``stream.rotation_weight_m``; 0:
        the controller preset's ratio).
    realtime_wait_s : float
        Real time: how long the simulator waits for a due step's answer before it holds the
        previous activations, s (its ``realtime_wait_s``; the controller's ``stream.step_wait_s``).
    foxglove_port : int, optional
        Serve the graph live to Foxglove on ``127.0.0.1:foxglove_port`` (as :func:`jaw_tasks.ros.graph.run_graph`;
        the simulator then draws ``/jaw/markers`` at 30 Hz).

    Raises
    ------
    TaskError
        A file that lasts less than two steps, or a monitor limit that is not a limit's name.
    ConfigError
        A monitor action not among the choices, or a limit that is not > 0.
    """
    limits = checked_monitor_limits(monitor, monitor_limits or {})
    config = run_config or RunConfig()
    options = {k: v for k, v in (read_options or {}).items() if v}
    model = build_model(config.model)
    source = RecordedSource(path, model, options.get('format', 'auto'),
                            **{k: v for k, v in options.items() if k != 'format'})
    h = config.h_s
    clock_period_s = CLOCK_PERIOD_STEPS * h
    # the last step still has a sample after it, also the step a delayed answer is for (lock-step waits for it)
    n_steps = math.floor(source.last_stamp_ns * 1e-9 / h + 1e-9) - 1 - actuation_delay_steps
    if n_steps < 1:
        raise TaskError(f'{Path(path).name}: lasts {source.last_stamp_ns * 1e-9:.4f} s, less than two steps')
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    bag_path = out / 'bag'
    lock = {'lock_step': not realtime}
    latency = {'stream.compensate_latency': compensate_latency, 'stream.actuation_delay_steps': actuation_delay_steps,
               'stream.measure_latency': measure_latency, 'stream.step_wait_s': realtime_wait_s,
               'stream.monitor': monitor, **limits}
    interval_s = 1.0 / source.recording.rate_hz if source.recording.rate_hz > 0 else h
    params: dict[str, dict[str, Any]] = {
        'recorder': {'use_sim_time': True, 'bag_path': str(bag_path), **lock},
        'inverse_controller': {'use_sim_time': True, 'h_s': h, **lock, 'target_stream': True,
                               'stream.point': point, 'stream.horizon_s': horizon_s, 'stream.delay_s': delay_s,
                               'stream.blend_s': blend_s, 'stream.rotation_weight_m': rotation_weight_m,
                               **latency, **parameter_overrides('model', config.controller_model or config.model),
                               **parameter_overrides('controller', config.controller)},
        'mocap_source': {'use_sim_time': True, 'file': str(path), 'pace': 'wall' if realtime else 'clock',
                         'lookahead_s': clock_period_s + 2 * interval_s + h, 'min_subscribers': 2,
                         **{k: v for k, v in options.items()}, **parameter_overrides('model', config.model)},
        'simulator': {'use_sim_time': True, 'h_s': h, **lock, **parameter_overrides('model', config.model),
                      'initial_posture': initial_posture, 'duration_s': n_steps * h, 'min_subscribers': 2,
                      'marker_rate_hz': 0.0, 'clock_period_s': clock_period_s,
                      'actuation_delay_steps': actuation_delay_steps, 'realtime_wait_s': realtime_wait_s},
    }
    add_foxglove_view(params, foxglove_port)
    if on_start is not None:
        on_start()
    return _finish(params, timeout_s, bag_path, model, point, processes, pin_cpus and not realtime)


def run_live_graph(input_topic: str, out_dir: str | Path, duration_s: float, run_config: RunConfig | None = None, *,
                   tracker_to_skull: tuple[float, ...] | None = None,
                   body_in_rigid_body: tuple[float, ...] | None = None, initial_posture: str = 'REST',
                   point: str = 'lower_incisor', horizon_s: float = 0.05, delay_s: float = 0.0,
                   timeout_s: float = 120.0, processes: bool = False, pin_cpus: bool = True,
                   measure_latency: bool = False, activation_timeout_s: float = 10.0) -> StreamGraphRun:
    """The real-time graph tracking a live driver's ``geometry_msgs/PoseStamped`` on ``input_topic``.

    ``mocap_source`` relays it (registration ``tracker_to_skull``, ``body_in_rigid_body``: 7 values
    ``[x, y, z, qx, qy, qz, qw]`` each, identity by default) for ``duration_s`` of simulated time.
    ``processes``, ``pin_cpus``, ``measure_latency``: as :func:`run_stream_graph`;
    ``activation_timeout_s``: the simulator's wait for the first answer, s (as in
    :func:`~jaw_tasks.ros.graph.run_graph`).
    """
    config = run_config or RunConfig()
    model = build_model(config.model)
    h = config.h_s
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    bag_path = out / 'bag'
    identity = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)
    params: dict[str, dict[str, Any]] = {
        'recorder': {'use_sim_time': True, 'bag_path': str(bag_path), 'lock_step': False},
        'inverse_controller': {'use_sim_time': True, 'h_s': h, 'lock_step': False, 'target_stream': True,
                               'stream.point': point, 'stream.horizon_s': horizon_s, 'stream.delay_s': delay_s,
                               'stream.measure_latency': measure_latency,
                               **parameter_overrides('model', config.controller_model or config.model),
                               **parameter_overrides('controller', config.controller)},
        'mocap_source': {'use_sim_time': True, 'input_topic': input_topic, 'min_subscribers': 2,
                         'tracker_to_skull': list(tracker_to_skull or identity),
                         'body_in_rigid_body': list(body_in_rigid_body or identity),
                         **parameter_overrides('model', config.model)},
        'simulator': {'use_sim_time': True, 'h_s': h, 'lock_step': False, **parameter_overrides('model', config.model),
                      'initial_posture': initial_posture, 'duration_s': float(duration_s), 'min_subscribers': 2,
                      'marker_rate_hz': 0.0, 'clock_period_s': CLOCK_PERIOD_STEPS * h,
                      'activation_timeout_s': float(activation_timeout_s)},
    }
    return _finish(params, timeout_s, bag_path, model, point, processes, pin_cpus)


def _finish(params: dict[str, dict[str, Any]], timeout_s: float, bag_path: Path, model: Any, point: str,
            processes: bool, pin_cpus: bool) -> StreamGraphRun:
    """Run the nodes, read the bag, and gather the outcome (the same way in both modes)."""
    start = time.monotonic()
    if processes:
        params_file = bag_path.parent / 'graph_params.yaml'
        params_file.write_text(yaml.safe_dump({n: {'ros__parameters': p} for n, p in params.items()},
                                              sort_keys=False))
        run = run_processes(params, params_file, timeout_s, pin_cpus, ending=('simulator',))
    else:
        run = _run(params, timeout_s)
    errors = list(run.errors)
    contents = read_bag(bag_path, allow_truncated=True)
    counts, ages, compensated, delay = _controller_report(contents)
    try:
        tracking = stream_tracking(contents, model, point, delay_s=delay)
    except TaskError as err:
        errors.append(str(err))
        tracking = None
    source = run.summaries.get('mocap_source', {})
    ending = run_ending(contents)
    status = EXIT_INTERRUPTED if run.interrupted else 1 if errors or not ending.complete else 0
    why = 'interrupted' if run.interrupted else '; '.join(errors) or ending.reason
    if ending.stopped_at_s is not None and not run.interrupted:
        why = f'{ending.ending} at t = {ending.stopped_at_s:.6f} s: {why}'
    if (bag_path / 'metadata.yaml').exists():
        mark_bag(bag_path, COMPLETE if status == 0 else INCOMPLETE, why)
    return StreamGraphRun(bag_path, ending.steps, ending.late_steps, int(source.get('samples', 0)),
                          int(source.get('sent', 0)), int(source.get('dropouts', 0)), run.published,
                          {t.name: contents.message_count(t.name) for t in contents.topics}, tuple(errors), tracking,
                          counts, ages, time.monotonic() - start, tuple(source.get('relayed_ages_s', ())), compensated,
                          ending, status, run.stopped_late, delay, why if status else '', dict(source))


def _controller_report(contents: BagContents) -> tuple[dict[str, int], tuple[float, ...], int, float]:
    """Stream events, per-answer sample ages (s), compensated answers and the delay (s) recorded in the bag.

    Stream events and the delay: the controller's last answer (a failed one carries no counts).
    """
    answers = [diagnostics_from_cdr(r.data).values for r in contents.records.get(m.DIAGNOSTICS, ())]
    last = next((v for v in reversed(answers) if 'stream_event' in v), {})
    counts = {k.removeprefix('stream.'): int(v) for k, v in last.items() if k.startswith('stream.')}
    ages = tuple(float(v['sample_age_s']) for v in answers if v.get('sample_age_s', 'nan') != 'nan')
    return counts, ages, int(last.get('latency.compensated_steps', 0)), float(last.get('stream_delay_s', 0.0))


def _run(params: dict[str, dict[str, Any]], timeout_s: float) -> ProcessRun:
    """The four nodes in one process until the simulator is done."""
    apply_loopback_defaults()
    from jaw_tasks.ros.nodes.controller import InverseControllerNode  # noqa: PLC0415 - rclpy after the env
    from jaw_tasks.ros.nodes.mocap_source import MocapSourceNode  # noqa: PLC0415
    from jaw_tasks.ros.nodes.recorder import RecorderNode  # noqa: PLC0415
    from jaw_tasks.ros.nodes.simulator import SimulatorNode  # noqa: PLC0415

    classes = {'recorder': RecorderNode, 'inverse_controller': InverseControllerNode,
               'mocap_source': MocapSourceNode, 'simulator': SimulatorNode}
    run = run_in_process(classes, params, timeout_s, source='mocap_source')
    return ProcessRun(run.published, run.errors, run.interrupted, run.stopped_late,
                      {name: node.summary() for name, node in run.nodes.items() if hasattr(node, 'summary')})
