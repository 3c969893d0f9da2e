"""Subscriptions that no executor dispatches: their messages are taken in batches when needed.

A subscription of a node spun by an executor costs, for every message, a wake-up of the executor
and a Python callback. A node that needs a topic's messages only at moments of its own choosing
(the recorder every few milliseconds, the controller when a state arrives, the simulator when it
draws a marker frame) takes them from :class:`PolledReaders` instead: the subscriptions live on a
helper node ``<owner>_readers`` (same context and namespace) that is never added to an executor,
and the middleware keeps up to the QoS depth of messages per topic until they are taken.
"""
from __future__ import annotations

from operator import itemgetter
from typing import Any

from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.subscription import Subscription

__all__ = ['PolledReaders']


def _never_called(_: bytes) -> None:
    """Callback of the polled subscriptions, which no executor dispatches."""


class PolledReaders:
    """Raw subscriptions of ``owner``'s that are polled, not dispatched (see the module doc).

    Parameters
    ----------
    owner
        The node they belong to: the helper node is ``<owner name>_readers`` in its context and
        namespace.
    """

    def __init__(self, owner: Node) -> None:
        self._node = Node(f'{owner.get_name()}_readers', namespace=owner.get_namespace(), context=owner.context,
                          start_parameter_services=False, enable_rosout=False)
        self._subscriptions: dict[str, Subscription] = {}

    def subscribe(self, topic: str, msg_type: Any, qos: QoSProfile) -> None:
        """Subscribe to ``topic`` (raw CDR bytes) with ``qos``; its depth is how many messages may wait."""
        self._subscriptions[topic] = self._node.create_subscription(msg_type, topic, _never_called, qos, raw=True)

    def take(self, topic: str) -> list[tuple[int, bytes]]:
        """Every message of ``topic`` that arrived since the last take: ``(receive time ns, bytes)``, in order."""
        subscription = self._subscriptions[topic]
        taken = []
        with subscription.handle:  # as rclpy's executors take a message
            while (message := subscription.handle.take_message(subscription.msg_type, True)) is not None:
                data, info = message
                taken.append((info['received_timestamp'], data))
        return taken

    def take_all(self) -> list[tuple[int, str, bytes]]:
        """Every message of every topic since the last take: ``(receive time ns, topic, bytes)`` by receive time."""
        taken = [(received_ns, topic, data) for topic in self._subscriptions for received_ns, data in self.take(topic)]
        taken.sort(key=itemgetter(0))
        return taken

    def destroy(self) -> None:
        """Destroy the helper node and its subscriptions."""
        self._node.destroy_node()
