"""A Foxglove WebSocket client for the tests (Python ``websockets``): subscribes to every channel, keeps what arrives.

It speaks the protocol as the Foxglove app does (subprotocol ``foxglove.sdk.v1``): reads the server's
``advertise``, sends ``subscribe`` for each channel, and reads the binary ``message data`` frames
(opcode 1, subscription id u32, log time u64, payload; little endian). Messages are decoded by
mcap_ros2 from the schema the server advertised, not by jaw_lab's codecs.
"""
from __future__ import annotations

import asyncio
import json
import struct
import threading
import time
from dataclasses import dataclass, field
from typing import Any

import websockets
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory

SUBPROTOCOL = 'foxglove.sdk.v1'
MESSAGE_DATA = 1
_HEADER = struct.Struct('<BIQ')


@dataclass
class Received:
    """What the client saw: the advertised channels by topic, and every message (topic, log time ns, payload)."""

    channels: dict[str, dict[str, Any]] = field(default_factory=dict)
    messages: list[tuple[str, int, bytes]] = field(default_factory=list)

    def payloads(self, topic: str) -> list[bytes]:
        """The payloads of ``topic``, in arrival order."""
        return [data for t, _, data in self.messages if t == topic]

    def decoded(self, topic: str) -> list[Any]:
        """The messages of ``topic`` decoded by mcap_ros2 from the advertised ros2msg schema."""
        channel = self.channels[topic]
        schema = Schema(id=1, name=channel['schemaName'], encoding=channel['schemaEncoding'],
                        data=channel['schema'].encode())
        decode = DecoderFactory().decoder_for(channel['encoding'], schema)
        assert decode is not None, channel['encoding']
        return [decode(data) for data in self.payloads(topic)]


class LiveClient:
    """Connects to ``ws://127.0.0.1:port`` (retrying until ``connect_timeout_s``) on its own thread.

    :attr:`subscribed` is set once every advertised channel is subscribed; the client runs until the
    server closes the connection or :meth:`stop`.
    """

    def __init__(self, port: int, connect_timeout_s: float = 120.0) -> None:
        self.port = port
        self.connect_timeout_s = connect_timeout_s
        self.received = Received()
        self.subscribed = threading.Event()
        self.error: BaseException | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._main, daemon=True)

    def start(self) -> LiveClient:
        """Start the client thread."""
        self._thread.start()
        return self

    def stop(self, timeout_s: float = 30.0) -> Received:
        """Ask the client to close, wait for its thread; return what it received."""
        self._stop.set()
        self._thread.join(timeout_s)
        assert not self._thread.is_alive(), 'the WebSocket client did not stop'
        return self.received

    def join(self, timeout_s: float = 60.0) -> Received:
        """Wait for the server to close the connection; return what the client received."""
        self._thread.join(timeout_s)
        assert not self._thread.is_alive(), 'the server did not close the connection'
        return self.received

    def _main(self) -> None:
        try:
            asyncio.run(self._run())
        except BaseException as err:  # reported by the test
            self.error = err

    async def _connect(self) -> Any:
        deadline = time.monotonic() + self.connect_timeout_s
        while True:
            try:
                return await websockets.connect(f'ws://127.0.0.1:{self.port}', subprotocols=[SUBPROTOCOL],
                                                max_size=None)
            except OSError:
                if time.monotonic() > deadline or self._stop.is_set():
                    raise
                await asyncio.sleep(0.02)

    async def _run(self) -> None:
        ws = await self._connect()
        subscriptions: dict[int, str] = {}
        try:
            while not self._stop.is_set():
                try:
                    frame = await asyncio.wait_for(ws.recv(), 0.1)
                except TimeoutError:
                    continue
                except websockets.ConnectionClosed:
                    return
                if isinstance(frame, str):
                    message = json.loads(frame)
                    if message['op'] == 'advertise':
                        new = [c for c in message['channels'] if c['topic'] not in self.received.channels]
                        for c in new:
                            self.received.channels[c['topic']] = c
                            subscriptions[len(subscriptions) + 1] = c['topic']
                        await ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [
                            {'id': i, 'channelId': self.received.channels[t]['id']} for i, t in subscriptions.items()
                            if t in {c['topic'] for c in new}]}))
                        self.subscribed.set()
                elif frame[0] == MESSAGE_DATA:
                    _, subscription, log_time_ns = _HEADER.unpack_from(frame)
                    self.received.messages.append((subscriptions[subscription], log_time_ns,
                                                   bytes(frame[_HEADER.size:])))
        finally:
            await ws.close()
