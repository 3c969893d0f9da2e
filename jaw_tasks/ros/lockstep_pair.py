"""A minimal rclpy lock-step pair: the machine's yardstick for the graph's step time (issue 14, target 2).

Two nodes exchange, per step, what the graph's lock-step pair exchanges and nothing else:
``pair_simulator`` publishes a state-sized message stamped ``t_i`` (the bytes of a ``/jaw/state``
``nav_msgs/Odometry``), ``pair_controller`` answers it with an activation-sized one (a
``/jaw/activations`` ``sensor_msgs/JointState`` of the model's 13 activations) stamped ``t_i``, and only then does
``pair_simulator`` publish the next state. They use what the graph uses: the executor of
:func:`jaw_tasks.ros.env.make_executor` (``EventsExecutor``), raw subscriptions, the graph's QoS
(reliable, transient local, depth 100). No numerics, no encoding (only the stamp is written into a
fixed message), no recorder, no other topic, so the step time of this pair is the least a lock-step
round trip of these two messages costs with rclpy on this machine, measured beside the graph
(``bench/bench_graph.py``).

:func:`run_pair` runs it in one process (both nodes on one executor) or in two processes, each
started as ``python -m jaw_tasks.ros.lockstep_pair --role ...`` and placed as ``jaw-lab run
--processes`` places the graph's pair (one CPU, ``SCHED_BATCH`` DDS threads,
:mod:`jaw_tasks.ros.placement`). Its step time is timed as the graph's: from the first answer to
the last.
"""
from __future__ import annotations

import argparse
import json
import os
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import JointState

from jaw_sim.model import build_model
from jaw_sim.state import JawState
from jaw_tasks.core.errors import GraphError
from jaw_tasks.ros.domain import ensure_domain
from jaw_tasks.ros.env import StopSignal, apply_loopback_defaults, make_executor, spin_until, wait_for_acks
from jaw_tasks.ros.placement import batch_dds_threads, cpu_plan
from jaw_tasks.ros.qos import PUBLISHER_QOS, subscriber_qos
from jaw_tasks.wire import messages as m

__all__ = ['PairRun', 'run_pair']

STATE_TOPIC = '/lockstep_pair/state'
ANSWER_TOPIC = '/lockstep_pair/answer'
_STAMP = struct.Struct('<iI')  # builtin_interfaces/Time right after the 4-byte CDR header
_STAMP_OFFSET = 4


class PairRun(NamedTuple):
    """Outcome of :func:`run_pair`: steps answered and the wall time from the first answer to the last, s."""

    steps: int
    stepping_time_s: float

    @property
    def step_time_s(self) -> float:
        """Mean wall time per step, s (as the graph's: ``stepping_time_s / (steps - 1)``)."""
        return self.stepping_time_s / (self.steps - 1)


def state_message() -> bytearray:
    """A ``/jaw/state`` message (its stamp is overwritten per step)."""
    state = JawState(np.eye(3), np.zeros(3), np.zeros(3), np.zeros(3), 0.0)
    return bytearray(m.odometry_cdr(state, np.zeros(3), 0))


def answer_message() -> bytearray:
    """A ``/jaw/activations`` message of the default model's activations (its stamp is overwritten per answer)."""
    names = build_model().activation_names
    return bytearray(m.activations_cdr(names, np.full(len(names), 0.5), 0))


def _stamp_of(data: bytes) -> int:
    sec, nanosec = _STAMP.unpack_from(data, _STAMP_OFFSET)
    return sec * 1_000_000_000 + nanosec


def _write_stamp(buffer: bytearray, t_ns: int) -> bytes:
    _STAMP.pack_into(buffer, _STAMP_OFFSET, *divmod(t_ns, 1_000_000_000))
    return bytes(buffer)


class PairSimulator(Node):
    """Publishes state ``t_i`` once the answer to ``t_(i-1)`` has arrived; done after ``steps`` answers."""

    def __init__(self, steps: int, h_ns: int = 1_000_000, **kwargs: Any) -> None:
        super().__init__('pair_simulator', **kwargs)
        self.n_steps, self.h_ns = steps, h_ns
        self.steps = 0
        self.error: str | None = None
        self.first_s = self.last_s = 0.0
        self._message = state_message()
        self._t_ns = 0
        self._pub = self.create_publisher(Odometry, STATE_TOPIC, PUBLISHER_QOS)
        self._sub = self.create_subscription(JointState, ANSWER_TOPIC, self.on_answer, subscriber_qos(True), raw=True)
        self._started = False

    @property
    def done(self) -> bool:
        """All steps answered, or an error."""
        return self.steps >= self.n_steps or self.error is not None

    def start_if_matched(self) -> bool:
        """Publish the first state once the controller's answer publisher and state reader have matched."""
        if not self._started and self._pub.get_subscription_count() > 0 and self._sub.get_publisher_count() > 0:
            self._started = True
            self._pub.publish(_write_stamp(self._message, self._t_ns))
        return self._started

    def on_answer(self, data: bytes) -> None:
        """An answer: if it answers the current state, count the step and publish the next state."""
        if self.done:
            return
        if _stamp_of(data) != self._t_ns:
            self.error = f'answer stamped {_stamp_of(data)} ns to the state at {self._t_ns} ns'
            return
        self.last_s = time.perf_counter()
        if self.steps == 0:
            self.first_s = self.last_s
        self.steps += 1
        if not self.done:
            self._t_ns += self.h_ns
            self._pub.publish(_write_stamp(self._message, self._t_ns))

    def finish(self) -> None:
        """Wait until the controller has acknowledged every state."""
        wait_for_acks([self._pub])


class PairController(Node):
    """Answers every state with an activation-sized message of the same stamp; done after ``steps`` answers."""

    def __init__(self, steps: int, **kwargs: Any) -> None:
        super().__init__('pair_controller', **kwargs)
        self.n_steps, self.answered = steps, 0
        self.error: str | None = None
        self._message = answer_message()
        self._pub = self.create_publisher(JointState, ANSWER_TOPIC, PUBLISHER_QOS)
        self.create_subscription(Odometry, STATE_TOPIC, self.on_state, subscriber_qos(True), raw=True)

    @property
    def done(self) -> bool:
        """Every state answered."""
        return self.answered >= self.n_steps

    def on_state(self, data: bytes) -> None:
        """Answer the state with its stamp."""
        _STAMP.pack_into(self._message, _STAMP_OFFSET, *_STAMP.unpack_from(data, _STAMP_OFFSET))
        self._pub.publish(bytes(self._message))
        self.answered += 1

    def finish(self) -> None:
        """Wait until the simulator has acknowledged every answer."""
        wait_for_acks([self._pub])


def _spin(nodes: list[Any], context: Any, timeout_s: float) -> None:
    """Spin ``nodes`` on one executor until every node is done (the simulator starts once matched)."""
    with StopSignal() as stop:
        executor = make_executor(context=context)
        for node in nodes:
            executor.add_node(node)
        simulator = next((n for n in nodes if isinstance(n, PairSimulator)), None)
        deadline = time.monotonic() + timeout_s
        if simulator is not None:
            while not simulator.start_if_matched():
                executor.spin_once(timeout_sec=0.01)
                if time.monotonic() > deadline:
                    raise GraphError('lock-step pair: the controller did not match')
        finished = spin_until(executor, lambda: all(n.done for n in nodes) or any(n.error for n in nodes), stop,
                              max(deadline - time.monotonic(), 0.0))
        for node in nodes:
            node.finish()
        errors = [n.error for n in nodes if n.error]
        for node in nodes:
            node.destroy_node()
        executor.shutdown()
        if errors or not finished:
            raise GraphError(f'lock-step pair: {"; ".join(errors) if errors else f"timeout after {timeout_s} s"}')


def _in_context(build: list[Any], timeout_s: float) -> list[Any]:
    """Create the nodes ``build`` (callables taking a context) in a fresh context and spin them to the end."""
    apply_loopback_defaults()
    ensure_domain()
    import rclpy  # noqa: PLC0415
    from rclpy.context import Context  # noqa: PLC0415
    from rclpy.signals import SignalHandlerOptions  # noqa: PLC0415

    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    try:
        nodes = [make(context) for make in build]
        _spin(nodes, context, timeout_s)
        return nodes
    finally:
        rclpy.try_shutdown(context=context)


def run_pair(steps: int = 500, *, processes: bool = False, pin_cpus: bool = True, timeout_s: float = 120.0) -> PairRun:
    """Run the pair for ``steps`` lock-step round trips and return the steps and their wall time.

    Parameters
    ----------
    steps : int
        Round trips (at least 2).
    processes : bool
        Each node in its own process (as ``ros2 run`` starts the graph's nodes) instead of one
        process with one executor.
    pin_cpus : bool
        Process mode: both on the graph's pair CPU and ``SCHED_BATCH`` DDS threads, as
        ``jaw-lab run --processes`` places the simulator and the controller.
    timeout_s : float
        Wall-time limit, s.

    Raises
    ------
    GraphError
        A node failed, did not match or did not finish within ``timeout_s``.
    """
    if steps < 2:
        raise GraphError(f'steps: at least 2, got {steps}')
    if not processes:
        simulator, _ = _in_context([lambda c: PairSimulator(steps, context=c),
                                    lambda c: PairController(steps, context=c)], timeout_s)
        return PairRun(simulator.steps, simulator.last_s - simulator.first_s)
    ensure_domain()  # both processes in one domain of their own
    env = dict(os.environ)
    apply_loopback_defaults(env)
    env['PYTHONPATH'] = os.pathsep.join([str(Path(__file__).resolve().parents[2]),
                                         *filter(None, [env.get('PYTHONPATH')])])
    pair_cpus = cpu_plan(['simulator'])['simulator']
    with tempfile.TemporaryDirectory() as tmp:
        report = Path(tmp) / 'pair.json'
        procs = [subprocess.Popen([sys.executable, '-P', '-m', __name__, '--role', role, '--steps', str(steps),
                                   '--report', str(report), '--timeout', str(timeout_s)], env=env,
                                  stderr=subprocess.PIPE) for role in ('controller', 'simulator')]
        try:
            batched: set[int] = set()
            if pin_cpus:
                for proc in procs:
                    os.sched_setaffinity(proc.pid, pair_cpus)
            deadline = time.monotonic() + timeout_s + 10.0
            while any(p.poll() is None for p in procs) and time.monotonic() < deadline:
                if pin_cpus:
                    for proc in procs:
                        batched |= batch_dds_threads(proc.pid, batched)
                time.sleep(0.05)
        finally:
            for proc in procs:
                if proc.poll() is None:
                    proc.kill()
                proc.wait()
        failed = [p for p in procs if p.returncode != 0]
        if failed or not report.exists():
            stderr = '; '.join(p.stderr.read().decode(errors='replace').strip()[-500:] for p in procs if p.stderr)
            raise GraphError(f'lock-step pair processes failed (exit {[p.returncode for p in procs]}): {stderr}')
        result = json.loads(report.read_text())
    return PairRun(result['steps'], result['stepping_time_s'])


def main(argv: list[str] | None = None) -> int:
    """One node of the pair in this process (``--role simulator`` writes ``--report``)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--role', choices=('simulator', 'controller'), required=True)
    parser.add_argument('--steps', type=int, required=True)
    parser.add_argument('--report', type=Path, required=True)
    parser.add_argument('--timeout', type=float, default=120.0)
    args = parser.parse_args(argv)
    if args.role == 'controller':
        _in_context([lambda c: PairController(args.steps, context=c)], args.timeout)
        return 0
    (simulator,) = _in_context([lambda c: PairSimulator(args.steps, context=c)], args.timeout)
    timing = {'steps': simulator.steps, 'stepping_time_s': simulator.last_s - simulator.first_s}
    args.report.write_text(json.dumps(timing))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
