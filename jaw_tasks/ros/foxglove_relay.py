"""A live view of a running graph in Foxglove: the graph's CDR messages served over the Foxglove WebSocket protocol.

:class:`FoxgloveRelay` starts a ``foxglove-sdk`` WebSocket server (its own ``foxglove.Context``, bound to
127.0.0.1 unless told otherwise; never the SDK's remote gateway) with one channel per topic:
message encoding ``cdr``, schema the ``ros2msg`` text the recorder writes into bags
(:func:`jaw_tasks.wire.msgdefs.message_definition`), so Foxglove decodes the live messages exactly as it
decodes a bag. :meth:`FoxgloveRelay.forward` logs the bytes as received, never re-serialized.

``/jaw/markers`` carries the skull meshes once, at the start (a latched message): the relay keeps the
first message of each latched topic and logs it again whenever a client subscribes, so a Foxglove
app that connects during the run still draws the skull.

The ``foxglove_view`` node (:mod:`jaw_tasks.ros.nodes.foxglove_view`) subscribes raw to the graph's
topics and forwards what it takes; ``jaw-lab run/stream --foxglove [PORT]`` adds it to the graph.
Open Foxglove → Open connection → Foxglove WebSocket → ``ws://127.0.0.1:8765``, and the layout that
``jaw-lab report`` writes beside a bag (:mod:`jaw_tasks.analysis.foxglove_layout`).
"""
from __future__ import annotations

import threading
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import foxglove
from foxglove.websocket import ServerListener

from jaw_tasks.core.errors import GraphError
from jaw_tasks.ros.parameters import setting
from jaw_tasks.wire.messages import MARKERS
from jaw_tasks.wire.msgdefs import message_definition

MESSAGE_ENCODING = 'cdr'
DEFAULT_HOST = '127.0.0.1'
DEFAULT_PORT = 8765
LATCHED_TOPICS = (MARKERS,)


@dataclass(frozen=True)
class FoxgloveViewSettings:
    """Parameters of the ``foxglove_view`` node.

    Parameters
    ----------
    host : str
        Address the WebSocket server binds to (127.0.0.1: this machine only).
    port : int
        TCP port of the server (0: any free port, logged).
    poll_period_s : float
        Forward the received messages every ... s of wall time.
    """

    host: str = setting(DEFAULT_HOST)
    port: int = setting(DEFAULT_PORT, int_range=(0, 65535))
    poll_period_s: float = setting(0.01, float_range=(0.001, 1.0))


class FoxgloveRelay(ServerListener):
    """A Foxglove WebSocket server with one CDR channel per topic (see the module doc).

    Parameters
    ----------
    topics : mapping of str to str
        Topic -> ROS type name (``pkg/msg/Type``), e.g. :data:`jaw_tasks.wire.messages.GRAPH_TOPICS`.
    host : str
        Bind address.
    port : int
        TCP port (0: any free port; :attr:`port` tells which).
    name : str
        Server name shown by Foxglove.
    latched : iterable of str
        Topics whose first message is logged again for every new subscriber.

    Raises
    ------
    GraphError
        The server cannot bind ``host:port`` (in use, not an address of this machine).
    RecorderError
        A type's message definition cannot be found.
    """

    def __init__(self, topics: Mapping[str, str], *, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT,
                 name: str = 'jaw_lab', latched: Iterable[str] = LATCHED_TOPICS) -> None:
        self._context = foxglove.Context()
        self._channels: dict[str, foxglove.Channel] = {}
        for topic, type_name in topics.items():
            definition = message_definition(type_name)
            schema = foxglove.Schema(name=definition.type_name, encoding=definition.encoding,
                                     data=definition.text.encode())
            self._channels[topic] = foxglove.Channel(topic, message_encoding=MESSAGE_ENCODING, schema=schema,
                                                     context=self._context)
        self._latched_topics = frozenset(latched) & set(topics)
        self._latched: dict[str, tuple[bytes, int]] = {}
        self._lock = threading.Lock()
        #: Messages forwarded per topic.
        self.forwarded = dict.fromkeys(topics, 0)
        try:
            self._server = foxglove.start_server(name=name, host=host, port=port, context=self._context,
                                                 server_listener=self)
        except RuntimeError as err:
            raise GraphError(f'foxglove: cannot serve on {host}:{port} (port: 0-65535, free; host: an address '
                             f'of this machine): {err}') from err

    @property
    def port(self) -> int:
        """The TCP port the server listens on."""
        return int(self._server.port)

    def forward(self, topic: str, data: bytes, log_time_ns: int) -> None:
        """Log ``data`` (the CDR bytes of one message of ``topic``) to every client subscribed to it.

        Parameters
        ----------
        topic : str
            One of the relay's topics (KeyError otherwise).
        data : bytes
            The serialized message, as received.
        log_time_ns : int
            Its receive time, ns since the epoch.
        """
        channel = self._channels[topic]
        if topic in self._latched_topics:
            with self._lock:
                self._latched.setdefault(topic, (bytes(data), log_time_ns))
        channel.log(data, log_time=log_time_ns)
        self.forwarded[topic] += 1

    def on_subscribe(self, client: Any, channel: Any) -> None:
        """Server callback: a client subscribed; log a latched topic's first message again."""
        with self._lock:
            latched = self._latched.get(channel.topic)
        if latched is not None:
            self._channels[channel.topic].log(latched[0], log_time=latched[1])

    def close(self) -> None:
        """Stop the server and close the channels."""
        self._server.stop()
        for channel in self._channels.values():
            channel.close()


def add_foxglove_view(params: dict[str, dict[str, Any]], port: int | None, marker_rate_hz: float = 30.0) -> None:
    """Add the ``foxglove_view`` node, serving on ``127.0.0.1:port``, to a graph's node parameters.

    Nothing when ``port`` is None. A simulator that draws no ``/jaw/markers`` (``marker_rate_hz`` 0) is
    set to draw them at ``marker_rate_hz`` (Hz of sim time), for the 3D panel.
    """
    if port is None:
        return
    params['foxglove_view'] = {'use_sim_time': True, 'host': DEFAULT_HOST, 'port': int(port)}
    if not params['simulator'].get('marker_rate_hz'):
        params['simulator']['marker_rate_hz'] = float(marker_rate_hz)
