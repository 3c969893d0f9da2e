"""ROS 2 node ``foxglove_view``: the graph live in Foxglove, over the Foxglove WebSocket protocol.

A thin shell over :class:`jaw_tasks.ros.foxglove_relay.FoxgloveRelay`: raw subscriptions to every topic
of the graph (transient local, so a view started after the graph still gets the latched skull
meshes and the recent history), taken every ``poll_period_s`` and forwarded as received, with their
receive time. It publishes nothing and never ends by itself (SIGINT stops it; in ``jaw-lab run`` the
graph stops it with the others).
"""
from __future__ import annotations

from typing import Any

from rclpy.clock import Clock, ClockType

from jaw_tasks.ros.env import run_node
from jaw_tasks.ros.foxglove_relay import FoxgloveRelay, FoxgloveViewSettings
from jaw_tasks.ros.message_types import message_class
from jaw_tasks.ros.nodes.base import GraphNodeBase
from jaw_tasks.ros.qos import subscriber_qos
from jaw_tasks.wire import messages as m

#: Reader queue depth per topic: the view may fall this far behind without losing messages.
VIEW_DEPTH = 100


class FoxgloveViewNode(GraphNodeBase):
    """Serves the graph's topics to Foxglove (see the module doc)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('foxglove_view', **kwargs)
        s = self.declare_settings(FoxgloveViewSettings)
        self.relay = FoxgloveRelay(m.GRAPH_TOPICS, host=s.host, port=s.port)
        for topic, type_name in m.GRAPH_TOPICS.items():
            self.readers.subscribe(topic, message_class(type_name), subscriber_qos(True, VIEW_DEPTH))
        self.create_timer(s.poll_period_s, self.on_poll, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f'Foxglove WebSocket server on ws://{s.host}:{self.relay.port}')

    def on_poll(self) -> None:
        """Forward what the subscriptions hold."""
        for received_ns, topic, data in self.readers.take_all():
            self.relay.forward(topic, data, received_ns)

    def finish(self) -> None:
        """Forward the last messages."""
        self.on_poll()

    def destroy_node(self) -> None:
        """Stop the server too."""
        self.relay.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """``ros2 run jaw_lab foxglove_view --ros-args --params-file config/foxglove_view.yaml [-p port:=8765]``."""
    return run_node(FoxgloveViewNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
