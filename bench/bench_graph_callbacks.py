"""Where the lock-step graph spends its time: µs per step in each callback and publish.

Run from the checkout (the graph keeps DDS in shared memory itself)::

    python bench/bench_graph_callbacks.py [--duration 2.0] [--processes]

Wraps every subscription and timer callback and ``Publisher.publish`` of the graph's nodes with a timer
(``time.perf_counter``, about 1 µs of overhead each), runs REST->OPEN at h = 1 ms with markers at
30 Hz (``--markers-hz``) once to compile and once measured, and prints one row per callback or published topic:
calls, µs per call and µs per simulator step. A callback's time includes the publishes it makes,
so the rows do not add up to the step time; the last line gives the wall time per step. With
``--processes`` each node runs in its own process (pinned as ``jaw-lab run --processes`` pins
them), started through this script so that it is timed the same way, and each row also gives the
CPU time of the node's process per step. ``--realtime`` times a real-time run (the simulator on the
wall clock) instead of lock-step. ``--stream`` runs the graph of ``jaw-lab stream`` instead (the
controller tracking a sampled stream: REST->OPEN exported as a 67 Hz CSV, as
``bench/bench_stream_realtime.py`` streams it). ``--profile N`` (with ``--processes``) also runs the
controller and the simulator under :mod:`cProfile` and prints each one's N costliest functions (own
time, µs per step; cProfile's overhead inflates the calls it counts, so read these as a ranking).
"""
from __future__ import annotations

import argparse
import cProfile
import importlib
import json
import os
import pstats
import sys
import tempfile
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from jaw_tasks.ros.domain import claim_domain, ensure_domain
from jaw_tasks.ros.env import apply_loopback_defaults

apply_loopback_defaults()
# never beside another graph in one domain (see jaw_tasks.ros.domain); a node process (--node) joins its graph's
if '--node' in sys.argv:
    ensure_domain()
else:
    claim_domain()

import rclpy.node  # noqa: E402
import rclpy.publisher  # noqa: E402

from jaw_tasks.core.loop import RunConfig  # noqa: E402
from jaw_tasks.ros import graph  # noqa: E402

#: The timer of the wrappers: wall time, or with ``--thread-time`` the CPU time of the calling thread
#: (which leaves out the time other threads run while it is preempted, e.g. a woken subscriber).
CLOCK = time.perf_counter
#: ``--profile``: profile the nodes of :data:`PROFILED` (process mode).
PROFILE = False
#: Label -> [calls, total seconds].
TOTALS: defaultdict[str, list[float]] = defaultdict(lambda: [0, 0.0])


def _timed(label: str, fn: Callable[..., Any]) -> Callable[..., Any]:
    def wrapped(*args: Any) -> Any:
        start = CLOCK()
        try:
            return fn(*args)
        finally:
            entry = TOTALS[label]
            entry[0] += 1
            entry[1] += CLOCK() - start
    return wrapped


def instrument() -> None:
    """Time every subscription and timer callback created from now on, and every publish."""
    create_subscription = rclpy.node.Node.create_subscription
    publish = rclpy.publisher.Publisher.publish

    def timed_subscription(node: rclpy.node.Node, msg_type: Any, topic: str, callback: Callable[[Any], None],
                           *args: Any, **kwargs: Any) -> Any:
        return create_subscription(node, msg_type, topic, _timed(f'{node.get_name()} <- {topic}', callback),
                                   *args, **kwargs)

    def timed_publish(publisher: rclpy.publisher.Publisher, msg: Any) -> None:
        _timed(f'publish {publisher.topic_name}', publish)(publisher, msg)

    create_timer = rclpy.node.Node.create_timer

    def timed_timer(node: rclpy.node.Node, period_s: float, callback: Callable[[], None],
                    *args: Any, **kwargs: Any) -> Any:
        label = f'{node.get_name()} timer {getattr(callback, "__name__", "callback")}'
        return create_timer(node, period_s, _timed(label, callback), *args, **kwargs)

    rclpy.node.Node.create_subscription = timed_subscription  # type: ignore[method-assign]
    rclpy.node.Node.create_timer = timed_timer  # type: ignore[method-assign]
    rclpy.publisher.Publisher.publish = timed_publish  # type: ignore[method-assign]


#: Nodes run under cProfile with ``--profile``.
PROFILED = ('inverse_controller', 'simulator')


def run_timed_node(module: str, totals_file: Path, ros_args: list[str], profile: bool) -> int:
    """Process mode: run node ``module`` with every callback and publish timed; write the totals.

    With ``profile``, the node runs under cProfile and its statistics go beside the totals (``.prof``).
    """
    instrument()
    profiler = cProfile.Profile() if profile else None
    try:
        if profiler is None:
            return importlib.import_module(module).main([sys.argv[0], *ros_args])
        return profiler.runcall(importlib.import_module(module).main, [sys.argv[0], *ros_args])
    finally:
        totals_file.write_text(json.dumps({'cpu_s': time.process_time(), 'totals': TOTALS}))
        if profiler is not None:
            profiler.dump_stats(str(totals_file.with_suffix('.prof')))


def print_profile(prof_file: Path, steps: int, top: int) -> None:
    """The ``top`` functions of a node's profile by own time: calls, µs per step own and cumulative."""
    stats = pstats.Stats(str(prof_file))
    rows = sorted(stats.stats.items(), key=lambda item: -item[1][2])[:top]  # type: ignore[attr-defined]
    print(f'\nprofile of {prof_file.name.split(".")[0]} (own / cumulative us per step):')
    for (file, line, name), (_, calls, own_s, cumulative_s, _) in rows:
        where = f'{Path(file).parent.name}/{Path(file).name}:{line}' if line else file
        print(f'  {own_s / steps * 1e6:8.1f} {cumulative_s / steps * 1e6:9.1f} {calls:8d}  {name} ({where})')


def timed_node_command(node_command: Callable[[str, Path, Path], list[str]]) -> Callable[[str, Path, Path], list[str]]:
    """A stand-in for ``node_command`` that starts the node through this script (totals beside its report)."""
    def command(name: str, params_file: Path, report_file: Path) -> list[str]:
        line = node_command(name, params_file, report_file)
        ros_args = line[line.index('--ros-args'):]
        timer = ['--thread-time'] if CLOCK is time.thread_time else []
        timer += ['--profile', '1'] if PROFILE and name in PROFILED else []
        return [sys.executable, __file__, *timer, '--node', graph.NODE_MODULES[name], '--totals',
                str(report_file.parent / f'{name}.totals.json'), *ros_args]
    return command


def main() -> None:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=2.0, help='sim time of the measured run, s')
    parser.add_argument('--processes', action='store_true', help='one process per node')
    parser.add_argument('--markers-hz', type=float, default=30.0, help='/jaw/markers rate in sim time (0: off)')
    parser.add_argument('--no-pin-cpus', action='store_true', help='process mode: leave the CPUs to the scheduler')
    parser.add_argument('--thread-time', action='store_true', help='time CPU time of the thread, not wall time')
    parser.add_argument('--realtime', action='store_true', help='real time (wall-clock stepping) instead of lock-step')
    parser.add_argument('--stream', action='store_true', help='the jaw-lab stream graph (a 67 Hz recording)')
    parser.add_argument('--profile', type=int, default=0, metavar='N',
                        help='with --processes: print the N costliest functions of the controller and simulator')
    parser.add_argument('--node', help=argparse.SUPPRESS)
    parser.add_argument('--totals', type=Path, help=argparse.SUPPRESS)
    args, ros_args = parser.parse_known_args()
    global CLOCK, PROFILE  # noqa: PLW0603 - one switch for all wrappers, set before any is made
    CLOCK = time.thread_time if args.thread_time else time.perf_counter
    PROFILE = args.profile > 0
    if args.node:
        raise SystemExit(run_timed_node(args.node, args.totals, ros_args, PROFILE))
    if args.profile and not args.processes:
        parser.error('--profile needs --processes (one profile per node process)')
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        if args.processes:
            graph.node_command = timed_node_command(graph.node_command)  # type: ignore[assignment]
        else:
            instrument()
        if args.stream:
            run = stream_run(folder, args)
        else:
            graph.run_graph('rest_to_open', RunConfig(), folder / 'warm', task_options={'duration_s': 0.05},
                            processes=args.processes, pin_cpus=not args.no_pin_cpus, timeout_s=600)
            TOTALS.clear()
            run = graph.run_graph('rest_to_open', RunConfig(), folder / 'run',
                                  task_options={'duration_s': args.duration}, marker_rate_hz=args.markers_hz,
                                  realtime=args.realtime, processes=args.processes, pin_cpus=not args.no_pin_cpus,
                                  timeout_s=600)
        if run.steps == 0:
            raise SystemExit(f'graph run took no step: {run.errors}')
        cpu_s: dict[str, float] = {}
        for prof_file in sorted((folder / 'run').rglob('*.totals.prof')):
            print_profile(prof_file, run.steps, args.profile)
        for totals_file in (folder / 'run').rglob('*.totals.json'):
            node = totals_file.name.split('.')[0]
            data = json.loads(totals_file.read_text())
            cpu_s[node] = data['cpu_s']
            TOTALS.update(data['totals'])
    if run.exit_status != 0 and not args.stream:
        raise SystemExit(f'graph run failed: {run.errors}')
    if args.stream:  # a real-time stream run may stop (the monitor): its costs up to the stop are still timed
        print(f'stream run: exit {run.exit_status} {run.reason}; answer rate {run.ending.answer_rate}')
    where = 'one process per node' if args.processes else 'one process'
    pacing = f'real time, {run.late_steps} late steps' if args.realtime else 'lock-step'
    what = 'REST->OPEN streamed at 67 Hz' if args.stream else f'REST->OPEN, markers {args.markers_hz:g} Hz'
    print(f'\n{what}, h = 1 ms, {where}, {pacing}, {run.steps} steps, load {os.getloadavg()[0]:.1f}\n')
    print(f'{"callback or publish":56s} {"calls":>7s} {"us/call":>9s} {"us/step":>9s}')
    for label, (calls, total_s) in sorted(TOTALS.items(), key=lambda item: -item[1][1]):
        print(f'{label:56s} {int(calls):7d} {total_s / calls * 1e6:9.1f} {total_s / run.steps * 1e6:9.1f}')
    if cpu_s:
        print('\nCPU time of each node process per step (whole run, start-up included):')
        for node, seconds in sorted(cpu_s.items()):
            print(f'  {node:20s} {seconds / run.steps * 1e6:9.0f} us')
    if not args.stream:
        print(f'\nwall time per step (first to last step): {run.stepping_time_s / (run.steps - 1) * 1e6:.0f} us')


def stream_run(folder: Path, args: argparse.Namespace) -> Any:
    """The stream graph on a 67 Hz recording of REST->OPEN (once to compile in lock-step, once measured)."""
    from bench_stream_realtime import default_recording

    from jaw_tasks.ros.stream_graph import run_stream_graph

    recording = default_recording(folder)
    run_stream_graph(recording, folder / 'warm', processes=args.processes, pin_cpus=not args.no_pin_cpus,
                     timeout_s=600)
    TOTALS.clear()
    return run_stream_graph(recording, folder / 'run', realtime=args.realtime, processes=args.processes,
                            pin_cpus=not args.no_pin_cpus, timeout_s=600)


if __name__ == '__main__':
    main()
