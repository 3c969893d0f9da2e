"""What the simulator's late-step marks and periodic diagnostics cost per step, against publishing ``/jaw/state``.

Run from the checkout::

    python bench/bench_late_steps.py [--repeats 15]

In one rclpy context with a raw subscriber on every topic, spun by an executor in a thread (so
each publish is delivered and taken, as in the one-process graph), it times per call (median of
``--repeats`` interleaved batches): the simulator's per-step ``/jaw/state`` (encode + publish: the
yardstick), a late-step mark (``late_step_cdr`` + publish on ``/jaw/simulator/late_steps``, only at
a late step), the on-time step's check (one integer comparison), and a periodic
``/jaw/simulator/diagnostics`` (encode + publish, once per ``diagnostics_period_s``). It prints µs
per call, the multiple of the yardstick, and the cost per step at 1 kHz for 20 % late steps and a
1 s diagnostics period. Absolute times move with the machine's load; the multiples are the result.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from jaw_tasks.ros.env import apply_loopback_defaults

apply_loopback_defaults()

import rclpy  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from sensor_msgs.msg import TimeReference  # noqa: E402

from jaw_sim.model import build_model  # noqa: E402
from jaw_tasks.core.postures import posture  # noqa: E402
from jaw_tasks.ros.qos import PUBLISHER_QOS, subscriber_qos  # noqa: E402
from jaw_tasks.wire import messages as m  # noqa: E402
from jaw_tasks.wire.diagnostics import OK, diagnostics_cdr  # noqa: E402

BATCH = 500


def _time(fn: Callable[[], object]) -> float:
    start = time.perf_counter()
    for _ in range(BATCH):
        fn()
    return (time.perf_counter() - start) / BATCH * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeats', type=int, default=15)
    args = parser.parse_args()
    model = build_model()
    state = posture('REST').state(model)
    context = Context()
    rclpy.init(context=context)
    try:
        node = Node('bench_late_steps', context=context)
        pubs = {t: node.create_publisher(c, t, PUBLISHER_QOS) for t, c in (
            (m.STATE, Odometry), (m.SIM_LATE_STEPS, TimeReference), (m.SIM_DIAGNOSTICS, DiagnosticArray))}
        reader = Node('bench_reader', context=context)
        for topic, pub in pubs.items():
            reader.create_subscription(pub.msg_type, topic, lambda _: None, subscriber_qos(False, 100000), raw=True)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(reader)
        spinner = threading.Thread(target=executor.spin, daemon=True)
        spinner.start()
        time.sleep(1.0)  # discovery
        counters = {'late': 3, 'published': 2}
        values = {'steps': 1000, 'late_steps': 200, 'lock_step': False, 'stepping_wall_time_s': repr(1.0),
                  'step_rate_hz': repr(999.0), 'late_steps_in_period': 200, 'period_step_rate_hz': repr(999.0)}
        cases: dict[str, Callable[[], object]] = {
            '/jaw/state (yardstick)': lambda: pubs[m.STATE].publish(m.odometry_cdr(state, model.com_body_m, 1000)),
            'late-step mark': lambda: pubs[m.SIM_LATE_STEPS].publish(m.late_step_cdr(1000, 0)),
            'on-time check': lambda: counters['late'] != counters['published'],
            'periodic diagnostics': lambda: pubs[m.SIM_DIAGNOSTICS].publish(
                diagnostics_cdr('simulator', OK, 'running', 1000, values)),
        }
        samples: dict[str, list[float]] = {k: [] for k in cases}
        for _ in range(args.repeats):
            for name, fn in cases.items():
                samples[name].append(_time(fn))
        us = {k: statistics.median(v) for k, v in samples.items()}
        executor.shutdown()
    finally:
        rclpy.try_shutdown(context=context)
    base = us['/jaw/state (yardstick)']
    print(f'{"per call":28}{"µs":>8}{"x /jaw/state":>14}')
    for name, value in us.items():
        print(f'{name:28}{value:>8.2f}{value / base:>14.3f}')
    per_step = 0.2 * us['late-step mark'] + 0.8 * us['on-time check'] + us['periodic diagnostics'] / 1000
    print(f'per step at 1 kHz, 20 % late, 1 s period: {per_step:.2f} µs ({per_step / base:.3f} x /jaw/state; '
          f'{np.round(100 * per_step / 1000, 3)} % of a 1 ms step)')


if __name__ == '__main__':
    main()
