"""Process set-up shared by the jaw_lab nodes: loopback-only DDS, signals, executor, ``main()``.

:func:`apply_loopback_defaults` must run before rclpy creates its DDS participant (before
``rclpy.init``): it keeps Fast DDS in shared memory (no UDP, no multicast) unless the user opts in
to network discovery with ``JAW_LAB_NETWORK_DISCOVERY=1``.

Executor: :func:`make_executor` returns rclpy's ``EventsExecutor`` (measured ~5x faster than the
``SingleThreadedExecutor`` for the lock-step round trip, see ``bench/bench_graph.py``). rclpy 7.1.6's
EventsExecutor raises ``SystemError`` for two-argument ``(msg, msg_info)`` subscription callbacks, so
every callback of the graph takes one argument.

Shutdown: SIGINT and SIGTERM do not tear rclpy down at once. :class:`StopSignal` turns them into a
flag, the spin loop returns, and each node's ``finish()`` runs while the context is still valid
(publishers wait until their messages are acknowledged, the recorder drains its queues and closes the
bag); only then is rclpy shut down.
"""
from __future__ import annotations

import os
import signal
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from types import FrameType, TracebackType
from typing import Any, Protocol

import yaml

from jaw_inverse.errors import InverseError
from jaw_sim.errors import JawSimError
from jaw_tasks.core.errors import TaskError
from jaw_tasks.ros.parameters import descriptor

#: Environment variable that lets the nodes use Fast DDS's default (network) discovery.
NETWORK_OPT_IN = 'JAW_LAB_NETWORK_DISCOVERY'
#: Exit status of a node that refused its parameters.
EXIT_BAD_PARAMETERS = 2
#: Exit status of a node that stopped on an error (timeout, failed solve, bad input).
EXIT_ERROR = 1
#: Spin granularity (s): how quickly a stop request or a finished node is noticed.
SPIN_PERIOD_S = 0.05


def apply_loopback_defaults(environ: dict[str, str] | os._Environ[str] | None = None) -> None:
    """Keep DDS traffic in shared memory unless ``JAW_LAB_NETWORK_DISCOVERY=1``; set the ament prefix.

    Sets ``FASTDDS_BUILTIN_TRANSPORTS=SHM`` and removes ``ROS_AUTOMATIC_DISCOVERY_RANGE`` and
    ``ROS_LOCALHOST_ONLY`` (either would switch UDP back on), and sets ``AMENT_PREFIX_PATH`` to
    ``sys.prefix`` if it is unset (the pip wheels do not set it). Call before ``rclpy.init``.

    Parameters
    ----------
    environ : mapping, optional
        Environment to modify (default ``os.environ``), e.g. the one of a child process.
    """
    env = os.environ if environ is None else environ
    if env.get(NETWORK_OPT_IN, '0') != '1':
        env['FASTDDS_BUILTIN_TRANSPORTS'] = 'SHM'
        env.pop('ROS_AUTOMATIC_DISCOVERY_RANGE', None)
        env.pop('ROS_LOCALHOST_ONLY', None)
    env.setdefault('AMENT_PREFIX_PATH', sys.prefix)


class StopSignal:
    """Context manager turning SIGINT and SIGTERM into :attr:`requested` (restored on exit).

    Must be entered in the main thread. A second signal is ignored (a terminal's Ctrl-C reaches a
    launcher and its node processes, which the launcher then stops once more); a third raises
    ``KeyboardInterrupt``, so a stuck shutdown can still be interrupted.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.requested = False
        self._count = 0
        self._previous: dict[int, Any] = {}

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        self._count += 1
        if self._count >= 3:  # the third signal
            raise KeyboardInterrupt
        self.requested = True

    def __enter__(self) -> StopSignal:
        """Install the handlers."""
        for sig in self.SIGNALS:
            self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        """Restore the previous handlers."""
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)


class GraphNode(Protocol):
    """What :func:`run_node` and the graph runner expect of a jaw_lab node."""

    @property
    def done(self) -> bool:
        """The node has finished its work (e.g. the simulator reached its duration, or failed)."""

    @property
    def error(self) -> str | None:
        """Why the node stopped on an error, or None."""

    @property
    def published(self) -> dict[str, int]:
        """Messages published per topic."""

    def finish(self) -> None:
        """Complete outstanding work (acknowledgements, draining, closing files) before shutdown."""


def make_executor(kind: str = 'events', context: Any = None) -> Any:
    """Return an executor: ``'events'`` (rclpy.experimental.EventsExecutor) or ``'single'``."""
    if kind == 'events':
        from rclpy.experimental import EventsExecutor  # noqa: PLC0415 - rclpy after the env is set
        return EventsExecutor(context=context)
    if kind == 'single':
        from rclpy.executors import SingleThreadedExecutor  # noqa: PLC0415
        return SingleThreadedExecutor(context=context)
    raise ValueError(f'executor: {kind!r} is not one of ["events", "single"]')


def spin_until(executor: Any, finished: Callable[[], bool], stop: StopSignal,
               timeout_s: float | None = None) -> bool:
    """Spin ``executor`` until ``finished()``, a stop request or ``timeout_s`` (wall clock, s).

    The executor runs its callbacks in its own (C++) loop (``spin_until_future_complete``): one
    Python call per run instead of one per callback. A wall-clock timer on the executor's first
    node checks ``finished``, the stop flag and the deadline every :data:`SPIN_PERIOD_S` and
    completes the future (the executor does not return on its own timeout while it is busy).

    Returns
    -------
    bool
        True if ``finished()`` became true.
    """
    from rclpy.clock import Clock, ClockType  # noqa: PLC0415
    from rclpy.task import Future  # noqa: PLC0415

    end = Future()
    deadline = None if timeout_s is None else time.monotonic() + timeout_s

    def check() -> None:
        if (finished() or stop.requested or not executor.context.ok()
                or (deadline is not None and time.monotonic() > deadline)) and not end.done():
            end.set_result(None)

    check()
    node = executor.get_nodes()[0]
    timer = node.create_timer(SPIN_PERIOD_S, check, clock=Clock(clock_type=ClockType.STEADY_TIME))
    try:
        while not end.done():
            executor.spin_until_future_complete(end, timeout_sec=SPIN_PERIOD_S)
            check()
    finally:
        node.destroy_timer(timer)
    return finished()


def wait_for_acks(publishers: Sequence[Any], timeout_s: float = 2.0) -> bool:
    """Wait until every subscriber acknowledged every message of ``publishers`` (shared deadline).

    Returns False if some were not acknowledged within ``timeout_s`` (e.g. a subscriber died).
    """
    from rclpy.duration import Duration  # noqa: PLC0415

    deadline = time.monotonic() + timeout_s
    return all(p.wait_for_all_acked(Duration(seconds=max(deadline - time.monotonic(), 0.0))) for p in publishers)


def write_report(path: Path, node: GraphNode, status: int) -> None:
    """Write a node's exit report: ``published`` counts per topic, ``error``, exit ``status``, ``summary``.

    ``summary``: what the node's ``summary()`` method returns (plain YAML values), if it has one.
    """
    summary = node.summary() if hasattr(node, 'summary') else {}
    report = {'published': dict(node.published), 'error': node.error, 'status': status, 'summary': summary}
    path.write_text(yaml.safe_dump(report, sort_keys=False), encoding='utf-8')


def run_node(factory: Callable[[], GraphNode], args: Sequence[str] | None = None) -> int:
    """The ``main()`` of every jaw_lab node: init, spin until done or stopped, finish, shut down.

    Parameters
    ----------
    factory : callable
        Builds the node (after ``rclpy.init``); may raise a configuration error, reported on
        stderr naming the parameter.
    args : sequence of str, optional
        Command-line arguments (``--ros-args ...``); default ``sys.argv``.

    Returns
    -------
    int
        Exit status: 0, :data:`EXIT_ERROR` if the node stopped on an error, or
        :data:`EXIT_BAD_PARAMETERS` if it refused its parameters.
    """
    apply_loopback_defaults()
    import rclpy  # noqa: PLC0415 - after the environment is set
    from rclpy.exceptions import InvalidParameterValueException, ParameterException  # noqa: PLC0415
    from rclpy.executors import ExternalShutdownException  # noqa: PLC0415
    from rclpy.signals import SignalHandlerOptions  # noqa: PLC0415

    rclpy.init(args=list(sys.argv if args is None else args), signal_handler_options=SignalHandlerOptions.NO)
    status = 0
    try:
        with StopSignal() as stop:
            try:
                node = factory()
            except (JawSimError, InverseError, TaskError, ParameterException,
                    InvalidParameterValueException) as err:
                print(f'error: invalid parameter: {err}', file=sys.stderr)
                return EXIT_BAD_PARAMETERS
            report = node.declare_parameter(  # type: ignore[attr-defined]
                'report_file', '', descriptor('YAML file to write the exit report to (published counts, error)')).value
            executor = make_executor()
            executor.add_node(node)
            try:
                spin_until(executor, lambda: node.done, stop)
                node.finish()
            except (KeyboardInterrupt, ExternalShutdownException):
                pass
            if node.error:
                print(f'error: {node.error}', file=sys.stderr)
                status = EXIT_ERROR
            if report:
                write_report(Path(report), node, status)
            node.destroy_node()  # type: ignore[attr-defined]
            executor.shutdown()
    finally:
        rclpy.try_shutdown()
    return status
