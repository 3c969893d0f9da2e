"""Benchmark the lock-step ROS 2 graph: steps/s of REST->OPEN at h = 1 ms with recording on.

Run from the checkout (the graph keeps DDS in shared memory itself)::

    python bench/bench_graph.py [--repeats 3] [--duration 0.5]

Prints one row per configuration: the library loop alone (controller + simulator, no ROS), the
one-process graph (EventsExecutor) with and without markers, and the graph with one process per
node (pinned to CPUs as ``jaw-lab run --processes`` does, and not); with ``/clock`` every 10 steps
(the ``jaw-lab run`` default) and every step. Steps/s are the simulator's steps over its stepping
wall time (first to last step, from its final ``/jaw/simulator/diagnostics``), so start-up
(imports, DDS discovery, REST posture, waiting for the first targets) is excluded; the whole wall
time is shown separately. The last row replays a library run's numerics
(:func:`replayed_compute`): what the graph costs beyond the controller and the simulator.

The machine's speed drifts (a shared VM), so the rows run in rounds, each configuration once per
round, and each rate is also given over the library loop of its round (``x lib``). Medians of
``--repeats`` rounds, with their range. Then a breakdown of the per-message ROS costs measured in
this process, and the cost of one ``/jaw/markers`` message through rclpy and through our encoder.
Issue 14's targets (step time over a minimal rclpy lock-step pair; late steps in real time) are
``bench_graph_targets.py``.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from jaw_tasks.ros.domain import claim_domain
from jaw_tasks.ros.env import apply_loopback_defaults

apply_loopback_defaults()
claim_domain()  # never beside another graph in one domain (see jaw_tasks.ros.domain)

import numpy as np  # noqa: E402

from jaw_inverse.controller import ControlResult  # noqa: E402
from jaw_inverse.fused import FusedController  # noqa: E402
from jaw_inverse.targets import StepTarget  # noqa: E402
from jaw_sim.fused import FusedSimulator  # noqa: E402
from jaw_sim.simulator import StepRecord  # noqa: E402
from jaw_sim.state import JawState  # noqa: E402
from jaw_tasks.core.loop import Run, RunConfig  # noqa: E402
from jaw_tasks.core.tasks import make_task  # noqa: E402
from jaw_tasks.ros.graph import CLOCK_PERIOD_STEPS, run_graph  # noqa: E402

TASK = 'rest_to_open'


def library_steps_per_s(duration_s: float) -> float:
    """Controller + simulator steps/s without ROS and without the time-series rows."""
    task = make_task(TASK, duration_s=duration_s)
    run = Run(task, RunConfig())
    n = task.n_steps(run.config.h_s)
    start = time.perf_counter()
    for _ in range(n):
        control = run.controller.compute(run.simulator.state, run.target())
        run.simulator.step(control.activations)
    return n / (time.perf_counter() - start)


def graph_steps_per_s(duration_s: float, *, processes: bool, marker_rate_hz: float,
                      clock_period_steps: int = CLOCK_PERIOD_STEPS, pin_cpus: bool = True) -> tuple[float, float, int]:
    """Steady lock-step steps/s, total wall time (s) and messages recorded, of one graph run."""
    with tempfile.TemporaryDirectory() as tmp:
        run = run_graph(TASK, RunConfig(), Path(tmp), processes=processes, task_options={'duration_s': duration_s},
                        marker_rate_hz=marker_rate_hz, clock_period_steps=clock_period_steps, pin_cpus=pin_cpus,
                        timeout_s=600)
        if run.exit_status != 0:
            raise SystemExit(f'graph run failed (processes={processes}, markers {marker_rate_hz} Hz, /clock every '
                             f'{clock_period_steps} steps, pinned {pin_cpus}): {run.errors}')
        return (run.steps - 1) / run.stepping_time_s, run.wall_time_s, sum(run.recorded.values())


def marker_costs(per_call_us) -> list[tuple[str, float]]:
    """One dynamic ``/jaw/markers`` (1500-triangle fragment): serialized by rclpy, and by our encoder."""
    from builtin_interfaces.msg import Time
    from rclpy.serialization import serialize_message

    from jaw_sim.meshes import load_model_mesh
    from jaw_tasks.ros.markers import FRAGMENT_MESH_NAME, MarkerBuilder

    muscles = [f'm{i}' for i in range(14)]
    builder = MarkerBuilder(muscles, fragment_mesh=load_model_mesh(FRAGMENT_MESH_NAME, 1500))
    args = (Time(sec=1), np.eye(3), np.zeros(3), np.zeros((14, 2, 3)), np.full(14, 0.5))
    return [('MarkerArray: build + rclpy serialize_message',
             per_call_us(lambda: serialize_message(builder.dynamic_markers(*args)), 20)),
            ('MarkerArray: build + encode CDR (jaw_tasks.ros.marker_cdr)',
             per_call_us(lambda: builder.dynamic_markers_cdr(*args), 200))]


def message_costs() -> list[tuple[str, float]]:
    """Per-message costs (µs) of the pieces of a step, measured in one process (median of 20 x 50)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node
    from sensor_msgs.msg import JointState

    from jaw_tasks.bag.writer import BagWriter
    from jaw_tasks.ros.env import make_executor
    from jaw_tasks.ros.qos import PUBLISHER_QOS, subscriber_qos
    from jaw_tasks.wire import messages as m

    names = [f'm{i}' for i in range(13)]
    a = np.linspace(0, 1, 13)
    nan = [float('nan')] * 13

    def per_call_us(fn, n: int = 2000) -> float:
        start = time.perf_counter()
        for _ in range(n):
            fn()
        return (time.perf_counter() - start) / n * 1e6

    def rclpy_message() -> JointState:
        msg = JointState(name=names, position=a, velocity=nan, effort=nan)
        msg.header.stamp.sec, msg.header.frame_id = 5, 'skull'
        return msg

    rows = [('JointState (13 names): build rclpy object', per_call_us(rclpy_message)),
            ('JointState (13 names): encode CDR (jaw_tasks.wire.cdr)',
             per_call_us(lambda: m.activations_cdr(names, a, 5))),
            *marker_costs(per_call_us)]
    context = Context()
    rclpy.init(context=context)
    try:
        pub_node, sub_node = Node('bench_pub', context=context), Node('bench_sub', context=context)
        executor = make_executor(context=context)
        executor.add_node(pub_node)
        executor.add_node(sub_node)
        for label, msg, raw in (('rclpy object, deserialize', rclpy_message(), False),
                                ('CDR bytes, raw + decode', m.activations_cdr(names, a, 5), True)):
            topic = f'/bench_{int(raw)}'
            pub = pub_node.create_publisher(JointState, topic, PUBLISHER_QOS)
            got = [0]

            def take(data: object, got: list[int] = got, raw: bool = raw) -> None:
                if raw:
                    m.activations_from_cdr(data, names)  # type: ignore[arg-type]
                got[0] += 1
            sub_node.create_subscription(JointState, topic, take, subscriber_qos(True), raw=raw)
            while pub.get_subscription_count() < 1:
                executor.spin_once(timeout_sec=0.01)
            publish_us, callback_us = [], []
            for _ in range(20):
                got[0] = 0
                publish_us.append(per_call_us(lambda: pub.publish(msg), 50))  # noqa: B023 - called in this iteration
                start = time.perf_counter()
                while got[0] < 50:
                    executor.spin_once(timeout_sec=0.1)
                callback_us.append((time.perf_counter() - start) / 50 * 1e6)
            rows.append((f'publish ({label.split(",")[0]})', statistics.median(publish_us)))
            rows.append((f'take + callback ({label})', statistics.median(callback_us)))
        executor.shutdown()
    finally:
        rclpy.try_shutdown(context=context)
    data = m.activations_cdr(names, a, 5)
    with tempfile.TemporaryDirectory() as tmp, BagWriter(Path(tmp) / 'bag') as writer:
        writer.add_topic('/x', 'sensor_msgs/msg/JointState')
        t = [0]

        def write() -> None:
            t[0] += 1000
            writer.write('/x', data, t[0], t[0])
        rows.append(('BagWriter.write (zstd chunks)', per_call_us(write, 20000)))
    return rows


#: (label, processes, markers Hz, /clock period in steps, pin CPUs) of the graph rows.
CONFIGURATIONS = (
    ('graph, one process, markers 30 Hz', False, 30.0, CLOCK_PERIOD_STEPS, False),
    ('graph, one process, no markers', False, 0.0, CLOCK_PERIOD_STEPS, False),
    ('graph, one process, markers, /clock every step', False, 30.0, 1, False),
    ('graph, one process per node, markers 30 Hz', True, 30.0, CLOCK_PERIOD_STEPS, True),
    ('graph, one process per node, markers, not pinned', True, 30.0, CLOCK_PERIOD_STEPS, False),
    ('graph, one process per node, markers, /clock every step', True, 30.0, 1, True))
#: Issue 4's targets (steps/s) for the first one-process and the first process row.
TARGETS = {CONFIGURATIONS[0][0]: 2000.0, CONFIGURATIONS[3][0]: 1000.0}


@contextmanager
def replayed_compute(duration_s: float) -> Iterator[None]:
    """Within: the nodes' ``FusedController.compute`` and ``FusedSimulator.step`` return a library run's results.

    The graph then does everything but the numerics (messages, DDS, executor, recording), so its
    rate is the ROS and node overhead alone. The states are the library run's, so every stamp and
    message is as in a real run.
    """
    task = make_task(TASK, duration_s=duration_s)
    run = Run(task, RunConfig())
    h_s = run.config.h_s
    controls, records, states = [], [], [run.simulator.state]
    for _ in range(task.n_steps(h_s) + 1):
        control = run.controller.compute(run.simulator.state, run.target())
        controls.append(control)
        records.append(run.simulator.step(control.activations))
        states.append(run.simulator.state)

    def compute(self: FusedController, state: JawState, target: StepTarget) -> ControlResult:
        return controls[round(state.t_s / h_s)]

    def step(self: FusedSimulator, activations: np.ndarray) -> StepRecord:
        i = round(self.state.t_s / h_s)
        self.reset(states[i + 1])
        return records[i]

    originals = FusedController.compute, FusedSimulator.step
    FusedController.compute, FusedSimulator.step = compute, step  # type: ignore[method-assign]
    try:
        yield
    finally:
        FusedController.compute, FusedSimulator.step = originals  # type: ignore[method-assign]


def main() -> None:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--duration', type=float, default=0.5, help='sim time per run, s (REST->OPEN: 0.5)')
    args = parser.parse_args()
    library_steps_per_s(0.05)  # compile / warm the caches
    graph_steps_per_s(0.05, processes=False, marker_rate_hz=0.0)
    library: list[float] = []
    rows: dict[str, list[tuple[float, float, int, float]]] = {c[0]: [] for c in CONFIGURATIONS}
    floor_label = 'graph, one process, markers 30 Hz, compute replayed'
    rows[floor_label] = []
    for round_number in range(1, args.repeats + 1):  # every configuration once: all see the same machine
        lib = library_steps_per_s(args.duration)
        library.append(lib)
        for label, processes, markers, period, pin in CONFIGURATIONS:
            rate, wall, messages = graph_steps_per_s(args.duration, processes=processes, marker_rate_hz=markers,
                                                     clock_period_steps=period, pin_cpus=pin)
            rows[label].append((rate, wall, messages, rate / lib))
        with replayed_compute(args.duration):
            rate, wall, messages = graph_steps_per_s(args.duration, processes=False, marker_rate_hz=30.0)
        rows[floor_label].append((rate, wall, messages, rate / lib))
        rates = ' '.join(f'{r[-1][0]:.0f}' for r in rows.values())
        print(f'round {round_number}: library {lib:.0f}, graph rows {rates}', flush=True)  # kept if a later run fails
    print()
    print(f'REST->OPEN, h = 1 ms, {args.duration} s of sim time; {args.repeats} rounds of every row, medians '
          '(range); x lib: steps/s over the library loop of the same round\n')
    print(f'{"configuration":56s} {"steps/s":>7s} {"range":>11s} {"us/step":>7s} {"x lib":>5s} {"wall s":>6s} '
          f'{"msgs":>5s}')
    lib = statistics.median(library)
    print(f'{"library loop (controller + simulator, no ROS)":56s} {lib:7.0f} {min(library):5.0f}-{max(library):<5.0f} '
          f'{1e6 / lib:7.0f}')
    for label, runs in rows.items():
        rate = statistics.median(r[0] for r in runs)
        spread = f'{min(r[0] for r in runs):5.0f}-{max(r[0] for r in runs):<5.0f}'
        print(f'{label:56s} {rate:7.0f} {spread} {1e6 / rate:7.0f} {statistics.median(r[3] for r in runs):5.2f} '
              f'{statistics.median(r[1] for r in runs):6.2f} {runs[0][2]:5d}')
    for label, target in TARGETS.items():
        rate = statistics.median(r[0] for r in rows[label])
        print(f'target >= {target:.0f} steps/s, {label}: {"met" if rate >= target else "NOT met"} ({rate:.0f})')
    print(f'\n{"per-message cost in one process":56s} {"us":>9s}')
    for name, us in message_costs():
        print(f'{name:56s} {us:9.1f}')


if __name__ == '__main__':
    main()
