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
wall clock) instead of lock-step.
"""
from __future__ import annotations

import argparse
import importlib
import json
import sys
import tempfile
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from jaw_tasks.ros.domain import claim_domain
from jaw_tasks.ros.env import apply_loopback_defaults

apply_loopback_defaults()
claim_domain()  # never beside another graph in one domain (see jaw_tasks.ros.domain)

import rclpy.node  # noqa: E402
import rclpy.publisher  # noqa: E402

from jaw_tasks.core.loop import RunConfig  # noqa: E402
from jaw_tasks.ros import graph  # noqa: E402

#: The timer of the wrappers: wall time, or with ``--thread-time`` the CPU time of the calling thread
#: (which leaves out the time other threads run while it is preempted, e.g. a woken subscriber).
CLOCK = time.perf_counter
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


def run_timed_node(module: str, totals_file: Path, ros_args: list[str]) -> int:
    """Process mode: run node ``module`` with every callback and publish timed; write the totals."""
    instrument()
    try:
        return importlib.import_module(module).main([sys.argv[0], *ros_args])
    finally:
        totals_file.write_text(json.dumps({'cpu_s': time.process_time(), 'totals': TOTALS}))


def timed_node_command(node_command: Callable[[str, Path, Path], list[str]]) -> Callable[[str, Path, Path], list[str]]:
    """A stand-in for ``node_command`` that starts the node through this script (totals beside its report)."""
    def command(name: str, params_file: Path, report_file: Path) -> list[str]:
        line = node_command(name, params_file, report_file)
        ros_args = line[line.index('--ros-args'):]
        timer = ['--thread-time'] if CLOCK is time.thread_time else []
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
    parser.add_argument('--node', help=argparse.SUPPRESS)
    parser.add_argument('--totals', type=Path, help=argparse.SUPPRESS)
    args, ros_args = parser.parse_known_args()
    global CLOCK  # noqa: PLW0603 - one switch for all wrappers, set before any is made
    CLOCK = time.thread_time if args.thread_time else time.perf_counter
    if args.node:
        raise SystemExit(run_timed_node(args.node, args.totals, ros_args))
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        if args.processes:
            graph.node_command = timed_node_command(graph.node_command)  # type: ignore[assignment]
        else:
            instrument()
        graph.run_graph('rest_to_open', RunConfig(), folder / 'warm', task_options={'duration_s': 0.05},
                        processes=args.processes, pin_cpus=not args.no_pin_cpus, timeout_s=600)
        TOTALS.clear()
        run = graph.run_graph('rest_to_open', RunConfig(), folder / 'run', task_options={'duration_s': args.duration},
                              marker_rate_hz=args.markers_hz, realtime=args.realtime,
                              processes=args.processes, pin_cpus=not args.no_pin_cpus, timeout_s=600)
        cpu_s: dict[str, float] = {}
        for totals_file in (folder / 'run').glob('*.totals.json'):
            node = totals_file.name.split('.')[0]
            data = json.loads(totals_file.read_text())
            cpu_s[node] = data['cpu_s']
            TOTALS.update(data['totals'])
    if run.exit_status != 0:
        raise SystemExit(f'graph run failed: {run.errors}')
    where = 'one process per node' if args.processes else 'one process'
    pacing = f'real time, {run.late_steps} late steps' if args.realtime else 'lock-step'
    print(f'REST->OPEN, h = 1 ms, markers {args.markers_hz:g} Hz, {where}, {pacing}, {run.steps} steps\n')
    print(f'{"callback or publish":56s} {"calls":>7s} {"us/call":>9s} {"us/step":>9s}')
    for label, (calls, total_s) in sorted(TOTALS.items(), key=lambda item: -item[1][1]):
        print(f'{label:56s} {int(calls):7d} {total_s / calls * 1e6:9.1f} {total_s / run.steps * 1e6:9.1f}')
    if cpu_s:
        print('\nCPU time of each node process per step (whole run, start-up included):')
        for node, seconds in sorted(cpu_s.items()):
            print(f'  {node:20s} {seconds / run.steps * 1e6:9.0f} us')
    print(f'\nwall time per step (first to last step): {run.stepping_time_s / (run.steps - 1) * 1e6:.0f} us')


if __name__ == '__main__':
    main()
