"""What every node of the graph shares: counted publishing, the error, finish and destroy.

:class:`GraphNodeBase` is the :class:`jaw_tasks.ros.env.GraphNode` that :func:`jaw_tasks.ros.env.run_node`
and the graph runner drive: ``published`` counts per topic (the graph checks them against the bag),
``error`` (the first failure, logged; ``done`` once set), ``finish()`` (wait until subscribers
acknowledged every message) and ``destroy_node()`` (the polled subscriptions too).
"""
from __future__ import annotations

from typing import Any, TypeVar

from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import QoSProfile

from jaw_tasks.ros.env import wait_for_acks
from jaw_tasks.ros.parameters import declare_config
from jaw_tasks.ros.polled import PolledReaders

__all__ = ['GraphNodeBase']

T = TypeVar('T')


class GraphNodeBase(Node):
    """A jaw_lab graph node (see the module doc).

    Parameters
    ----------
    name : str
        Node name.
    **kwargs
        Passed to :class:`rclpy.node.Node` (``context``, ``parameter_overrides``, ...).
    """

    def __init__(self, name: str, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        #: Why the node stopped on an error (the first one), or None.
        self.error: str | None = None
        #: Messages published per topic (0 for every topic it can publish).
        self.published: dict[str, int] = {}
        self._pubs: dict[str, Publisher] = {}
        self._readers: PolledReaders | None = None

    @property
    def done(self) -> bool:
        """True after an error (subclasses add their end)."""
        return self.error is not None

    def declare_settings(self, cls: type[T], prefix: str = '', *, read_only: bool = True) -> T:
        """Declare the parameters of the dataclass ``cls`` (:func:`jaw_tasks.ros.parameters.declare_config`)."""
        return declare_config(self, prefix, cls, read_only=read_only)

    def add_publisher(self, topic: str, msg_type: Any, qos: QoSProfile) -> Publisher:
        """Create the counted publisher of ``topic`` (waited for by :meth:`finish`)."""
        self._pubs[topic] = publisher = self.create_publisher(msg_type, topic, qos)
        self.published[topic] = 0
        return publisher

    def publish(self, topic: str, msg: object, publisher: Publisher | None = None) -> None:
        """Publish ``msg`` (an rclpy message or its CDR bytes) on ``topic`` and count it.

        ``publisher``: another publisher of the same topic (e.g. a latched one), counted alike.
        """
        (publisher or self._pubs[topic]).publish(msg)
        self.published[topic] += 1

    @property
    def readers(self) -> PolledReaders:
        """The node's polled subscriptions (created on first use, destroyed with the node)."""
        if self._readers is None:
            self._readers = PolledReaders(self)
        return self._readers

    def fail(self, error: str) -> None:
        """Stop on ``error``: log it; the first one is kept in :attr:`error`."""
        if self.error is None:
            self.error = error
        self.get_logger().error(error)

    def finish(self) -> None:
        """Wait until subscribers have acknowledged every message of the counted publishers."""
        wait_for_acks(list(self._pubs.values()))

    def destroy_node(self) -> None:
        """Destroy the polled subscriptions too."""
        if self._readers is not None:
            self._readers.destroy()
        super().destroy_node()
