"""Run a task through the ROS 2 graph (simulator, inverse_controller, task_streamer, recorder).

:func:`run_graph` starts the four nodes with the parameters that reproduce
:func:`jaw_tasks.core.loop.run_task` for the same task and :class:`RunConfig`: in one process
(default; one ``EventsExecutor``, see :mod:`jaw_tasks.ros.env`) or as four processes started the way
``ros2 run`` starts them (``python -m <module> --ros-args --params-file <out>/graph_params.yaml``). It
waits for the end of the task, shuts every node down cleanly (also on SIGINT/SIGTERM), and rebuilds
the run's :class:`~jaw_tasks.core.timeseries.TimeSeries` from the bag
(:func:`jaw_tasks.analysis.series.series_from_bag`). In
lock-step the series equals the library's to round-off (tests: 1e-9).

Process mode shutdown order: the simulator and the streamer exit by themselves at the end of the
task after their subscribers acknowledged every message; then the controller, then the recorder
(which drains its queues and closes the bag) get SIGINT.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import yaml

from jaw_sim.model import build_model
from jaw_tasks.analysis.series import series_from_bag
from jaw_tasks.bag.reader import BagContents, read_bag
from jaw_tasks.bag.status import mark_bag
from jaw_tasks.core.errors import BagError, GraphError, InputError, TaskError
from jaw_tasks.core.loop import RunConfig
from jaw_tasks.core.outputs import COMPLETE, INCOMPLETE
from jaw_tasks.core.tasks import Task, make_task
from jaw_tasks.core.timeseries import TimeSeries
from jaw_tasks.ros.domain import ensure_domain
from jaw_tasks.ros.env import (
    StopSignal,
    apply_loopback_defaults,
)
from jaw_tasks.ros.foxglove_relay import add_foxglove_view
from jaw_tasks.ros.in_process import STOP_GRACE_S, run_in_process
from jaw_tasks.ros.parameters import parameter_overrides
from jaw_tasks.ros.placement import CRITICAL_PAIR, batch_dds_threads, cpu_plan
from jaw_tasks.wire import messages as m
from jaw_tasks.wire.diagnostics import diagnostics_from_cdr

#: Node name -> module whose ``main()`` runs it (``ros2 run jaw_lab <name>`` runs the same).
NODE_MODULES = {'recorder': 'jaw_tasks.ros.nodes.recorder', 'inverse_controller': 'jaw_tasks.ros.nodes.controller',
                'task_streamer': 'jaw_tasks.ros.nodes.streamer', 'simulator': 'jaw_tasks.ros.nodes.simulator',
                'mocap_source': 'jaw_tasks.ros.nodes.mocap_source',
                'foxglove_view': 'jaw_tasks.ros.nodes.foxglove_view'}
#: Exit status of a run stopped by SIGINT/SIGTERM.
EXIT_INTERRUPTED = 130
#: Lock-step defaults: ``/clock`` every 10 steps; the streamer 20 steps ahead of it (see run_graph).
CLOCK_PERIOD_STEPS = 10
LOOKAHEAD_STEPS = 20
#: One process: wall time (s) the streamer may take, after the simulator's last step, to publish its
#: last targets (real time: paced on the wall clock, it can lag a step or two; process mode waits
#: for it to exit as well).
STREAMER_GRACE_S = 2.0


@dataclass(frozen=True)
class GraphRun:
    """Outcome of :func:`run_graph`.

    Attributes
    ----------
    bag_path : Path
        The bag folder (``metadata.yaml`` + ``<name>_0.mcap``).
    series : TimeSeries or None
        The run rebuilt from the bag (None if the bag holds no complete step).
    published : dict
        Messages per topic that the nodes say they published (their ``published`` counters; in
        process mode from their exit reports, ``report_file``).
    recorded : dict
        Messages per topic in the bag.
    steps : int
        Simulator steps recorded (``/jaw/muscles`` messages; in lock-step the rows of ``series``, in
        real time more: a state the controller dropped as stale has no answer, hence no row).
    exit_status : int
        0 complete, 1 a node failed (``errors``), 130 interrupted.
    errors : tuple of str
        What failed, per node.
    wall_time_s : float
        Wall time of the run, s.
    late_steps : int
        Real time: steps the simulator took without fresh activations (it held the previous
        ones): the late-step marks in the bag; 0 in lock-step.
    stepping_time_s : float
        Wall time from the simulator's first step to its last, s (its last diagnostics; 0 if
        none): ``(steps - 1) / stepping_time_s`` is the graph's step rate without start-up.
    rejected_frames : int
        ``/jaw/target_pose`` frames the controller rejected (its last diagnostics; see
        :class:`jaw_tasks.wire.validation.TargetPoseGuard`).
    """

    bag_path: Path
    series: TimeSeries | None
    published: dict[str, int]
    recorded: dict[str, int]
    steps: int
    exit_status: int
    errors: tuple[str, ...]
    wall_time_s: float
    late_steps: int = 0
    stepping_time_s: float = 0.0
    rejected_frames: int = 0


def graph_parameters(task_name: str, task: Task, run_config: RunConfig, bag_path: Path, *, realtime: bool = False,
                     task_options: Mapping[str, float] | None = None, marker_rate_hz: float = 30.0,
                     activation_timeout_s: float = 10.0, lookahead_steps: int = LOOKAHEAD_STEPS,
                     clock_period_steps: int = CLOCK_PERIOD_STEPS) -> dict[str, dict[str, Any]]:
    """Parameters of each node that reproduce ``run_task(task, run_config)`` (see :func:`run_graph`).

    Raises
    ------
    TaskError
        In lock-step, if ``lookahead_steps`` is below ``clock_period_steps`` (the graph would wait
        for targets that only the next clock tick releases), or either is below 1.
    """
    if clock_period_steps < 1 or lookahead_steps < 1:
        raise TaskError(f'clock_period_steps ({clock_period_steps}) and lookahead_steps ({lookahead_steps}) '
                        'must be at least 1')
    if realtime:
        lookahead_steps = 1  # the controller tracks the latest target, one step ahead (paced on the wall clock)
    elif lookahead_steps < clock_period_steps:
        raise TaskError(f'lookahead_steps ({lookahead_steps}) must be at least clock_period_steps '
                        f'({clock_period_steps}) in lock-step: the streamer releases targets on clock ticks')
    common = {'use_sim_time': True, 'h_s': run_config.h_s}
    lock = {'lock_step': not realtime}
    patient = task.model_config(run_config.model)
    own = task.model_config(run_config.controller_model or run_config.model)
    return {
        'recorder': {'use_sim_time': True, 'bag_path': str(bag_path), **lock},
        'inverse_controller': {**common, **lock, **parameter_overrides('model', own),
                               **parameter_overrides('controller', run_config.controller)},
        # the streamer's readers: the controller, the recorder and, drawing the target triad, the simulator
        'task_streamer': {**common, 'task': task_name, 'lookahead_steps': int(lookahead_steps),
                          'min_subscribers': 3 if marker_rate_hz > 0 else 2,
                          'pace': 'wall' if realtime else 'clock',
                          **parameter_overrides('model', run_config.model),
                          **{f'task_options.{k}': float(v) for k, v in (task_options or {}).items()}},
        'simulator': {**common, **lock, **parameter_overrides('model', patient), 'initial_posture': task.start.name,
                      'duration_s': float(task.duration_s), 'min_subscribers': 2,
                      'marker_rate_hz': float(marker_rate_hz),
                      'clock_period_s': clock_period_steps * run_config.h_s,
                      'activation_timeout_s': float(activation_timeout_s)},
    }


def check_graph_config(run_config: RunConfig) -> None:
    """Refuse what the graph does not carry: activation dynamics (no topic records the excitations yet).

    Raises
    ------
    InputError
        ``controller.activation_dynamics`` is not ``'none'`` (run it in the library: ``--no-ros``).
    """
    if run_config.controller.activation_dynamics != 'none':
        raise InputError(f"controller.activation_dynamics: {run_config.controller.activation_dynamics!r} runs in the "
                         f"library only (--no-ros): the graph has no topic for the excitations; allowed here: 'none'")


def run_graph(task_name: str, run_config: RunConfig, out_dir: Path, *, processes: bool = False,
              realtime: bool = False, task_options: dict[str, float] | None = None,
              marker_rate_hz: float = 30.0, activation_timeout_s: float = 10.0,
              lookahead_steps: int = LOOKAHEAD_STEPS, clock_period_steps: int = CLOCK_PERIOD_STEPS,
              pin_cpus: bool = True, timeout_s: float | None = None, foxglove_port: int | None = None) -> GraphRun:
    """Run task ``task_name`` through the graph, record ``out_dir/bag``, and return the outcome.

    Parameters
    ----------
    task_name : str
        A task of :data:`jaw_tasks.core.tasks.TASKS`.
    run_config : RunConfig
        Step, patient and controller models, controller settings.
    out_dir : Path
        Folder for the bag (``out_dir/bag``, must not exist) and ``graph_params.yaml``.
    processes : bool
        One process per node (as ``ros2 run``) instead of one process.
    realtime : bool
        Simulator on the wall clock; the controller tracks the latest target.
    task_options : dict, optional
        Task options (``duration_s``, ``bite_force_N``, ``force_ramp_s``).
    marker_rate_hz : float
        ``/jaw/markers`` rate in sim time (0: off).
    activation_timeout_s : float
        Lock-step: wall time the simulator waits for an answer before failing, s.
    lookahead_steps : int
        Lock-step: the streamer publishes the targets this many steps ahead of the clock (1: exactly
        one step ahead, on the critical path; the default takes it off). At least
        ``clock_period_steps``. Real time: always 1 (the controller tracks the latest target).
    clock_period_steps : int
        ``/clock`` every this many steps (1: every step). Every node receives each tick (its
        sim-time clock), so fewer ticks save work; the stamps of the data topics, not ``/clock``,
        drive the lock-step. In real time the streamer paces itself on the wall clock
        (``pace: wall``) and uses the ticks only to keep its sim time in step.
    pin_cpus : bool
        Process mode: pin the simulator and the controller to one CPU and the other nodes to the
        remaining CPUs (:func:`jaw_tasks.ros.placement.cpu_plan`), and give the pair's DDS threads
        ``SCHED_BATCH`` (:func:`jaw_tasks.ros.placement.batch_dds_threads`). On 2 cores, 4 alternating
        pairs measured 796-857 steps/s pinned against 682-985 left to the scheduler (medians 820 and 745;
        ``bench/bench_graph.py``); the batch DDS threads gave 860 against 753 steps/s (4 pairs).
        Lock-step only: in real time the pair does not take turns (the simulator's wall-clock timer
        ticks 4 times per step while the controller computes), and pinned it was late more often:
        median 1,951 against 1,296 late steps of 2,000 in 5 alternating pairs at load 4-5
        (``bench/bench_graph_targets.py`` measures real time in both modes).
    timeout_s : float, optional
        Wall-time limit of the whole run, s (default: none).
    foxglove_port : int, optional
        Serve the graph live to Foxglove on ``127.0.0.1:foxglove_port`` (the ``foxglove_view`` node,
        :func:`jaw_tasks.ros.foxglove_relay.add_foxglove_view`; 0: any free port); default: no live view.

    The graph runs in ``ROS_DOMAIN_ID`` if it is set; otherwise this process claims a domain no
    other jaw_lab process holds (:func:`jaw_tasks.ros.domain.claim_domain`), so that two graphs on
    one machine never cross their topics.

    Raises
    ------
    TaskError
        Unknown task or option. ``GraphError`` if a process cannot be started. ``InputError``: see
        :func:`check_graph_config`.
    KeyboardInterrupt
        SIGINT or SIGTERM came after the task had ended (the bag is closed and marked complete);
        one during the run ends it early instead (``exit_status`` 130).
    """
    check_graph_config(run_config)
    task = make_task(task_name, run_config.model, **(task_options or {}))
    task.n_steps(run_config.h_s)  # InputError if the run would have no step
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    bag_path = out_dir / 'bag'
    params = graph_parameters(task_name, task, run_config, bag_path, realtime=realtime, task_options=task_options,
                              marker_rate_hz=marker_rate_hz, activation_timeout_s=activation_timeout_s,
                              lookahead_steps=lookahead_steps, clock_period_steps=clock_period_steps)
    add_foxglove_view(params, foxglove_port)
    params_file = out_dir / 'graph_params.yaml'
    params_file.write_text(yaml.safe_dump({n: {'ros__parameters': p} for n, p in params.items()}, sort_keys=False))
    start = time.monotonic()
    if processes:
        published, errors, interrupted, stopped_late, _ = run_processes(
            params, params_file, timeout_s, pin_cpus and not realtime, ending=('simulator', 'task_streamer'))
    else:
        published, errors, interrupted, stopped_late = _run_in_process(params, params_file, timeout_s)
    status = EXIT_INTERRUPTED if interrupted else (1 if errors else 0)
    if (bag_path / 'metadata.yaml').exists():
        mark_bag(bag_path, COMPLETE if status == 0 else INCOMPLETE,
                 'interrupted' if interrupted else '; '.join(errors))
    if stopped_late:  # Ctrl-C after the run had ended (its bag is complete): stop here, before decoding
        raise KeyboardInterrupt
    try:
        contents = read_bag(bag_path, allow_truncated=True)
    except BagError as err:  # no bag at all: the recorder ended before it opened one (its error is in errors)
        return GraphRun(bag_path, None, published, {}, 0, status or 1, (*errors, str(err)), time.monotonic() - start)
    model = build_model(task.model_config(run_config.model))
    try:
        series = series_from_bag(contents, model, run_config.h_s, complete_steps_only=True)
    except BagError as err:  # no complete step: the run failed before its first answer
        errors.append(str(err))
        series = None
        if status == 0 and (bag_path / 'metadata.yaml').exists():
            mark_bag(bag_path, INCOMPLETE, str(err))
    status = status or (1 if errors else 0)
    return GraphRun(bag_path, series, published, {t.name: contents.message_count(t.name) for t in contents.topics},
                    len(contents.records.get(m.MUSCLES, ())), status, tuple(errors), time.monotonic() - start,
                    *simulator_report(contents), _rejected_frames(contents))


def _rejected_frames(contents: BagContents) -> int:
    """Target frames the controller rejected, from its last diagnostics message (0 if none)."""
    records = contents.records.get(m.DIAGNOSTICS, ())
    return int(diagnostics_from_cdr(records[-1].data).values.get('rejected_frames', 0)) if records else 0


def simulator_report(contents: BagContents) -> tuple[int, float]:
    """Late steps (the bag's late-step marks) and stepping wall time, s (the last simulator diagnostics; 0.0: none)."""
    late = len(contents.records.get(m.SIM_LATE_STEPS, ()))
    records = contents.records.get(m.SIM_DIAGNOSTICS, ())
    if not records:
        return late, 0.0
    return late, float(diagnostics_from_cdr(records[-1].data).values.get('stepping_wall_time_s', 0.0))


def _run_in_process(params: dict[str, dict[str, Any]], params_file: Path,
                    timeout_s: float | None) -> tuple[dict[str, int], list[str], bool, bool]:
    apply_loopback_defaults()
    from jaw_tasks.ros.nodes.controller import InverseControllerNode  # noqa: PLC0415 - rclpy after the env
    from jaw_tasks.ros.nodes.recorder import RecorderNode  # noqa: PLC0415
    from jaw_tasks.ros.nodes.simulator import SimulatorNode  # noqa: PLC0415
    from jaw_tasks.ros.nodes.streamer import TaskStreamerNode  # noqa: PLC0415

    classes = {'recorder': RecorderNode, 'inverse_controller': InverseControllerNode,
               'task_streamer': TaskStreamerNode, 'simulator': SimulatorNode}
    run = run_in_process(classes, params, timeout_s, source='task_streamer', source_grace_s=STREAMER_GRACE_S)
    return run.published, run.errors, run.interrupted, run.stopped_late


def node_environment() -> dict[str, str]:
    """Environment of a node process: this one, loopback-only DDS, and this checkout importable.

    Its ``ROS_DOMAIN_ID`` is this process's (:func:`~jaw_tasks.ros.domain.ensure_domain`, claimed
    here if unset), so that a process started before the graph (a tracker driver) meets the graph's
    nodes: without it, it sat in domain 0 and the graph never heard it.
    """
    ensure_domain()
    env = dict(os.environ)
    apply_loopback_defaults(env)
    root = str(Path(__file__).resolve().parents[2])
    env['PYTHONPATH'] = os.pathsep.join([root, *filter(None, [env.get('PYTHONPATH')])])
    return env


def node_command(name: str, params_file: Path, report_file: Path) -> list[str]:
    """Command line of node ``name``, as ``ros2 run jaw_lab <name> --ros-args ...`` would run it.

    ``-P``: the modules come from this checkout (:func:`node_environment`), never from the working
    directory, which may hold another one.
    """
    return [sys.executable, '-P', '-m', NODE_MODULES[name], '--ros-args', '--params-file', str(params_file),
            '-p', f'report_file:={report_file}']


class ProcessRun(NamedTuple):
    """What :func:`run_processes` saw.

    As :class:`jaw_tasks.ros.in_process.InProcessRun`, with each node's ``summary`` (from its exit
    report, :func:`jaw_tasks.ros.env.write_report`) in place of the node objects.
    """

    published: dict[str, int]
    errors: list[str]
    interrupted: bool
    stopped_late: bool
    summaries: dict[str, dict[str, Any]]


def run_processes(params: Mapping[str, Mapping[str, Any]], params_file: Path, timeout_s: float | None,
                  pin_cpus: bool = True, *, ending: Sequence[str] = ('simulator',)) -> ProcessRun:
    """Run the nodes of ``params`` (names of :data:`NODE_MODULES`) as one process each, to the end.

    The run ends when every node of ``ending`` has exited by itself (or a node failed, the timeout,
    SIGINT/SIGTERM; a failed controller first gives the simulator :data:`~jaw_tasks.ros.in_process.STOP_GRACE_S`
    to read its stop and exit); then the nodes still running get SIGINT in the order: ``ending``, the others,
    the recorder last (it drains its queues and closes the bag). ``params_file`` holds ``params``
    (``--params-file``); each node writes its exit report next to it. ``pin_cpus``: see
    :func:`run_graph`. The nodes share a ROS domain no other jaw_lab graph holds
    (:func:`jaw_tasks.ros.domain.ensure_domain`, unless ``ROS_DOMAIN_ID`` is set).
    """
    env = node_environment()  # claims the domain
    names = list(params)
    reports = {name: params_file.parent / f'{name}.report.yaml' for name in names}
    for path in reports.values():
        path.unlink(missing_ok=True)
    procs: dict[str, subprocess.Popen[bytes]] = {}
    errors: list[str] = []
    interrupted = False
    plan = cpu_plan(names)
    try:
        with StopSignal() as stop:
            for name in names:
                try:
                    procs[name] = subprocess.Popen(node_command(name, params_file, reports[name]), env=env,
                                                   stderr=subprocess.PIPE)
                    if pin_cpus:
                        os.sched_setaffinity(procs[name].pid, plan[name])  # DDS threads, created later, inherit it
                except OSError as err:
                    raise GraphError(f'{name}: cannot start {NODE_MODULES[name]}: {err}') from err
            deadline = None if timeout_s is None else time.monotonic() + timeout_s
            batched: set[int] = set()
            while not stop.requested and any(procs[n].poll() is None for n in ending):
                if pin_cpus:  # DDS creates its threads as the nodes start: look again each round
                    for name in CRITICAL_PAIR:
                        batched |= batch_dds_threads(procs[name].pid, batched)
                if any(p.poll() not in (None, 0) for p in procs.values()):
                    controller = procs.get('inverse_controller')
                    if controller is not None and controller.poll() not in (None, 0) and 'simulator' in procs:
                        _await_exit(procs['simulator'], STOP_GRACE_S)  # it reads the stop and ends by itself
                    break
                if deadline is not None and time.monotonic() > deadline:
                    errors.append(f'graph: timeout after {timeout_s} s')
                    break
                time.sleep(0.05)
            interrupted = stop.requested
            for name in (*ending, *(n for n in names if n not in ending and n != 'recorder'), 'recorder'):
                _stop_process(procs[name])
            stopped_late = stop.requested and not interrupted
    finally:
        for proc in procs.values():
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    published: dict[str, int] = {}
    summaries: dict[str, dict[str, Any]] = {}
    for name, proc in procs.items():
        stderr = proc.stderr.read().decode(errors='replace') if proc.stderr else ''
        report = yaml.safe_load(reports[name].read_text()) if reports[name].exists() else None
        if report is None:
            errors.append(f'{name}: exited with status {proc.returncode} without a report: {stderr.strip()[-2000:]}')
            continue
        if report['error'] or proc.returncode != 0:
            errors.append(f'{name}: {report["error"] or f"exit status {proc.returncode}"}')
        for topic, count in report['published'].items():
            published[topic] = published.get(topic, 0) + count
        summaries[name] = report.get('summary') or {}
    return ProcessRun(published, errors, interrupted, stopped_late, summaries)


def _await_exit(proc: subprocess.Popen[bytes], timeout_s: float) -> None:
    """Wait up to ``timeout_s`` for ``proc`` to exit by itself."""
    try:
        proc.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        pass


def _stop_process(proc: subprocess.Popen[bytes], timeout_s: float = 20.0) -> None:
    """SIGINT a running node process and wait for it (SIGKILL after ``timeout_s``)."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        proc.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
