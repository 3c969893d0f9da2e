"""Run the graph from a tracking file: ``mocap_source`` in place of ``task_streamer``.

:func:`run_stream_graph` starts the simulator, the controller (``target_stream: true``), the recorder
and a :class:`~jaw_tasks.ros.nodes.mocap_source.MocapSourceNode` in one process (one executor) or,
with ``processes``, as one process per node, the way ``ros2 run`` starts them (the launcher and
the CPU placement of :func:`jaw_tasks.ros.graph.run_processes`); it runs until the simulator has
covered the recording, and returns the counts and the tracking errors
(:func:`jaw_tasks.analysis.stream_tracking.stream_tracking`). Lock-step (default): the source is
paced on ``/clock``, the run is deterministic; real time: the source on the wall clock.
:func:`run_live_graph` is the real-time graph relaying a live driver.

Both modes read the outcome the same way: steps and late steps from the simulator's last
diagnostics in the bag, stream events and sample ages from the controller's, the source's counts
from its ``summary()`` (in process mode from its exit report).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from jaw_sim.model import build_model
from jaw_tasks.analysis.stream_tracking import StreamTracking, stream_tracking
from jaw_tasks.bag.reader import BagContents, read_bag
from jaw_tasks.core.errors import TaskError
from jaw_tasks.core.loop import RunConfig
from jaw_tasks.io.source import RecordedSource
from jaw_tasks.ros.env import (
    apply_loopback_defaults,
)
from jaw_tasks.ros.graph import ProcessRun, run_processes, simulator_report
from jaw_tasks.ros.in_process import run_in_process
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
    answers given for a later step than their state's (latency compensation).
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


def run_stream_graph(path: str | Path, out_dir: str | Path, run_config: RunConfig | None = None, *,
                     realtime: bool = False, initial_posture: str = 'REST', point: str = 'lower_incisor',
                     read_options: dict[str, Any] | None = None, horizon_s: float = 0.03, delay_s: float = 0.0,
                     timeout_s: float = 120.0, processes: bool = False, pin_cpus: bool = True,
                     compensate_latency: bool = True, actuation_delay_steps: int = 0,
                     measure_latency: bool = False, monitor: str = 'stop',
                     monitor_limits: dict[str, float] | None = None,
                     rotation_weight_m: float = 0.0) -> StreamGraphRun:
    """Stream the tracking file ``path`` through the graph; bag in ``out_dir/bag`` (must not exist).

    Parameters
    ----------
    realtime : bool
        Simulator on the wall clock and the source paced on it (default: lock-step on ``/clock``).
    point : str
        Body point interpolated and tracked (the controller's ``stream.point``).
    read_options : dict, optional
        ``format``, ``length_unit``, ``angle_unit``, ``frame``, ``point`` of the file.
    horizon_s, delay_s : float
        The controller's ``stream.horizon_s`` and ``stream.delay_s``.
    processes : bool
        One process per node, as ``ros2 run`` starts them (default: one process).
    pin_cpus : bool
        Process mode: the CPU placement of :func:`jaw_tasks.ros.graph.run_graph` (``pin_cpus``).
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
               'stream.measure_latency': measure_latency, 'stream.monitor': monitor, **limits}
    interval_s = 1.0 / source.recording.rate_hz if source.recording.rate_hz > 0 else h
    params: dict[str, dict[str, Any]] = {
        'recorder': {'use_sim_time': True, 'bag_path': str(bag_path), **lock},
        'inverse_controller': {'use_sim_time': True, 'h_s': h, **lock, 'target_stream': True,
                               'stream.point': point, 'stream.horizon_s': horizon_s, 'stream.delay_s': delay_s,
                               'stream.rotation_weight_m': rotation_weight_m,
                               **latency, **parameter_overrides('model', config.controller_model or config.model),
                               **parameter_overrides('controller', config.controller)},
        'mocap_source': {'use_sim_time': True, 'file': str(path), 'pace': 'wall' if realtime else 'clock',
                         'lookahead_s': clock_period_s + 2 * interval_s + h, 'min_subscribers': 2,
                         **{k: v for k, v in options.items()}, **parameter_overrides('model', config.model)},
        'simulator': {'use_sim_time': True, 'h_s': h, **lock, **parameter_overrides('model', config.model),
                      'initial_posture': initial_posture, 'duration_s': n_steps * h, 'min_subscribers': 2,
                      'marker_rate_hz': 0.0, 'clock_period_s': clock_period_s,
                      'actuation_delay_steps': actuation_delay_steps},
    }
    return _finish(params, timeout_s, bag_path, model, point, processes, pin_cpus)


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
    try:
        tracking = stream_tracking(contents, model, point)
    except TaskError as err:
        errors.append(str(err))
        tracking = None
    source = run.summaries.get('mocap_source', {})
    late_steps, _ = simulator_report(contents)
    steps, counts, ages, compensated = _controller_report(contents)
    return StreamGraphRun(bag_path, steps, late_steps, int(source.get('samples', 0)), int(source.get('sent', 0)),
                          int(source.get('dropouts', 0)), run.published,
                          {t.name: contents.message_count(t.name) for t in contents.topics}, tuple(errors), tracking,
                          counts, ages, time.monotonic() - start, tuple(source.get('relayed_ages_s', ())), compensated)


def _controller_report(contents: BagContents) -> tuple[int, dict[str, int], tuple[float, ...], int]:
    """Steps, stream events, per-answer sample ages (s) and compensated answers recorded in the bag.

    Steps: the simulator's last diagnostics or the muscle messages (one per step), whichever counts
    more: a run stopped by the controller ends without a final simulator diagnostics, so its last
    periodic one counts only the steps up to then. Stream events: the controller's last answer.
    """
    sim = contents.records.get(m.SIM_DIAGNOSTICS, ())
    steps = max(int(diagnostics_from_cdr(sim[-1].data).values['steps']) if sim else 0,
                len(contents.records.get(m.MUSCLES, ())))
    answers = [diagnostics_from_cdr(r.data).values for r in contents.records.get(m.DIAGNOSTICS, ())]
    last = next((v for v in reversed(answers) if 'stream_event' in v), {})  # a failed answer carries no counts
    counts = {k.removeprefix('stream.'): int(v) for k, v in last.items() if k.startswith('stream.')}
    ages = tuple(float(v['sample_age_s']) for v in answers if v.get('sample_age_s', 'nan') != 'nan')
    return steps, counts, ages, int(last.get('latency.compensated_steps', 0))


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
