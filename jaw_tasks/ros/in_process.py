"""Run a set of graph nodes in this process, on one executor, until the simulator is done.

The one-process mode of :func:`jaw_tasks.ros.graph.run_graph` (simulator, controller, task streamer,
recorder) and of :func:`jaw_tasks.ros.stream_graph.run_stream_graph` (the same with a
``mocap_source``) share it: build the nodes with their parameters, spin until the simulator is done
or a node fails (or the timeout, or SIGINT/SIGTERM), give the target source a grace period to
publish its last targets, stop the publishers, let the recorder drain, destroy everything. When
the controller stops, the simulator gets up to :data:`STOP_GRACE_S` to read the stop and end by itself.
"""
from __future__ import annotations

import threading
from collections.abc import Mapping
from typing import Any, NamedTuple

from jaw_tasks.ros.domain import ensure_domain
from jaw_tasks.ros.env import StopSignal, apply_loopback_defaults, make_executor, spin_until

#: Wall time the simulator may take to read a node's stop and stop itself (its final diagnostics
#: then say so), s; it looks every 20 ms.
STOP_GRACE_S = 5.0


class InProcessRun(NamedTuple):
    """What :func:`run_in_process` saw.

    ``nodes``: the node objects (destroyed, their counters kept); ``published``: messages per
    topic, all nodes; ``errors``: ``'<node>: <error>'`` lines, a timeout included; ``interrupted``:
    a stop signal ended the run; ``stopped_late``: a stop signal came after the run had ended.
    """

    nodes: dict[str, Any]
    published: dict[str, int]
    errors: list[str]
    interrupted: bool
    stopped_late: bool


class _NoSignal:
    """Stand-in for :class:`StopSignal` off the main thread (signals cannot be handled there)."""

    requested = False

    def __enter__(self) -> _NoSignal:
        return self

    def __exit__(self, *exc: object) -> None:
        return None


def run_in_process(classes: Mapping[str, Any], params: Mapping[str, Mapping[str, Any]], timeout_s: float | None,
                   *, source: str, source_grace_s: float = 0.0) -> InProcessRun:
    """Run the nodes ``classes`` (name -> node class; one ``simulator``, one ``recorder``) to the end.

    Parameters
    ----------
    classes : mapping
        Node name -> node class, created in this order with ``params[name]`` as overrides.
    params : mapping
        Node name -> parameter values.
    timeout_s : float, optional
        Wall time the simulator may take, s (None: no limit); past it the run is an error.
    source : str
        The node that publishes the targets (``task_streamer`` or ``mocap_source``).
    source_grace_s : float
        Wall time the source may take after the simulator is done (a wall-paced streamer can be a
        step behind), s; 0: none.
    """
    apply_loopback_defaults()
    ensure_domain()  # never in another graph's domain (jaw_tasks.ros.domain)
    import rclpy  # noqa: PLC0415 - after the environment is set
    from rclpy.context import Context  # noqa: PLC0415
    from rclpy.parameter import Parameter  # noqa: PLC0415
    from rclpy.signals import SignalHandlerOptions  # noqa: PLC0415

    if 'foxglove_view' in params:  # the live view (jaw_tasks.ros.foxglove_relay.add_foxglove_view)
        from jaw_tasks.ros.nodes.foxglove_view import FoxgloveViewNode  # noqa: PLC0415
        classes = {'foxglove_view': FoxgloveViewNode, **classes}  # first: a port in use fails before the rest
    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    nodes: dict[str, Any] = {}
    try:
        with StopSignal() if threading.current_thread() is threading.main_thread() else _NoSignal() as stop:
            executor = make_executor(context=context)
            for name, cls in classes.items():
                overrides = [Parameter(k, value=v) for k, v in params[name].items()]
                nodes[name] = cls(context=context, parameter_overrides=overrides)
                executor.add_node(nodes[name])
            sim = nodes['simulator']

            def failed() -> bool:
                return any(n.error for n in nodes.values())
            spin_until(executor, lambda: sim.done or failed(), stop, timeout_s)  # type: ignore[arg-type]
            controller = nodes.get('inverse_controller')
            if controller is not None and controller.error and not sim.done and not stop.requested:
                # the controller stopped: the simulator reads its stop and ends by itself
                spin_until(executor, lambda: sim.done, stop, STOP_GRACE_S)  # type: ignore[arg-type]
            if source_grace_s > 0 and sim.done and not failed():
                spin_until(executor, lambda: nodes[source].done or failed(), stop,  # type: ignore[arg-type]
                           source_grace_s)
            interrupted = stop.requested
            for name in ('simulator', source, 'inverse_controller'):
                executor.remove_node(nodes[name])  # nothing new is published while the recorder drains
                nodes[name].finish()
            nodes['recorder'].finish()
            published: dict[str, int] = {}
            for node in nodes.values():
                for topic, count in getattr(node, 'published', {}).items():
                    published[topic] = published.get(topic, 0) + count
            errors = [f'{n}: {node.error}' for n, node in nodes.items() if node.error]
            if not sim.done and not interrupted and not errors:
                errors.append(f'simulator: timeout after {timeout_s} s at step {sim.steps}')
            for node in nodes.values():
                node.destroy_node()
            executor.shutdown()
            stopped_late = stop.requested and not interrupted
    finally:
        rclpy.try_shutdown(context=context)
    return InProcessRun(nodes, published, errors, interrupted, stopped_late)
