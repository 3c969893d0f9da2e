"""Where the one-process lock-step graph spends its time: µs per step in each callback and publish.

Run from the checkout (the graph keeps DDS in shared memory itself)::

    python bench/bench_graph_callbacks.py [--duration 2.0]

Wraps every subscription callback and ``Publisher.publish`` of the graph's nodes with a timer
(``time.perf_counter``, about 1 µs of overhead each), runs REST->OPEN at h = 1 ms with markers at
30 Hz once to compile and once measured, and prints one row per callback or published topic:
calls, µs per call and µs per simulator step. A callback's time includes the publishes it makes,
so the rows do not add up to the step time; the last line gives the wall time per step.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from jaw_tasks.ros_env import apply_loopback_defaults  # noqa: E402

apply_loopback_defaults()

import rclpy.node  # noqa: E402
import rclpy.publisher  # noqa: E402

from jaw_tasks.experiment import RunConfig  # noqa: E402
from jaw_tasks.graph import run_graph  # noqa: E402

#: Label -> [calls, total seconds].
TOTALS: defaultdict[str, list[float]] = defaultdict(lambda: [0, 0.0])


def _timed(label: str, fn: Callable[..., Any]) -> Callable[..., Any]:
    def wrapped(*args: Any) -> Any:
        start = time.perf_counter()
        try:
            return fn(*args)
        finally:
            entry = TOTALS[label]
            entry[0] += 1
            entry[1] += time.perf_counter() - start
    return wrapped


def instrument() -> None:
    """Time every subscription callback created from now on, and every publish."""
    create_subscription = rclpy.node.Node.create_subscription
    publish = rclpy.publisher.Publisher.publish

    def timed_subscription(node: rclpy.node.Node, msg_type: Any, topic: str, callback: Callable[[Any], None],
                           *args: Any, **kwargs: Any) -> Any:
        return create_subscription(node, msg_type, topic, _timed(f'{node.get_name()} <- {topic}', callback),
                                   *args, **kwargs)

    def timed_publish(publisher: rclpy.publisher.Publisher, msg: Any) -> None:
        _timed(f'publish {publisher.topic_name}', publish)(publisher, msg)

    rclpy.node.Node.create_subscription = timed_subscription  # type: ignore[method-assign]
    rclpy.publisher.Publisher.publish = timed_publish  # type: ignore[method-assign]


def main() -> None:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=2.0, help='sim time of the measured run, s')
    args = parser.parse_args()
    instrument()
    with tempfile.TemporaryDirectory() as tmp:
        run_graph('rest_to_open', RunConfig(), Path(tmp) / 'warm', task_options={'duration_s': 0.05}, timeout_s=600)
        TOTALS.clear()
        run = run_graph('rest_to_open', RunConfig(), Path(tmp) / 'run', task_options={'duration_s': args.duration},
                        timeout_s=600)
    if run.exit_status != 0:
        raise SystemExit(f'graph run failed: {run.errors}')
    print(f'REST->OPEN, h = 1 ms, markers 30 Hz, one process, {run.steps} steps\n')
    print(f'{"callback or publish":56s} {"calls":>7s} {"us/call":>9s} {"us/step":>9s}')
    for label, (calls, total_s) in sorted(TOTALS.items(), key=lambda item: -item[1][1]):
        print(f'{label:56s} {int(calls):7d} {total_s / calls * 1e6:9.1f} {total_s / run.steps * 1e6:9.1f}')
    print(f'\nwall time per step (first to last step): {run.stepping_time_s / (run.steps - 1) * 1e6:.0f} us')


if __name__ == '__main__':
    main()
