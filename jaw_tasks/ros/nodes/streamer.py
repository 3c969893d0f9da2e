"""ROS 2 node ``task_streamer``: streams the targets of a task (:mod:`jaw_tasks.core.tasks`) in sim time.

Once ``min_subscribers`` readers of ``/jaw/target_pose`` have matched (in the graph: the controller,
the recorder and, with markers, the simulator; so that none misses the first targets, however late
its process discovers this one) it publishes the target pose for ``t_0`` and the targets of
``t_1 .. t_{L-1}`` (``lookahead_steps`` L); on each ``/clock`` tick ``t_i`` it publishes the targets up to
``t_{i+L}``: ``/jaw/target_pose`` (the task's pose at ``t_k``) and, when the task's model has a bite
plane (clenches), ``/jaw/target_constraint_forces`` (``task.bite_target_N(t_k)`` on ``RBITE``), stamped
``t_k``. A lock-step controller whose model has a bite plane waits for both; without one there is
no force target to stream or wait for. With L > 1 the controller
already holds the targets when a state arrives, so the streamer is off the lock-step critical path.
The clock may tick less often than every step (the simulator's ``clock_period_s``): a tick then
releases several samples at once, and L must be at least the clock period in steps, or the lock-step
graph waits for targets that only the next tick would release (the simulator's activation timeout
then reports it). It computes ``t_k`` by adding ``h`` to its own ``t_{k-1}`` exactly as the simulator
does, so the samples are the library's to the last bit. After the task's last step it is done.

With ``pace: wall`` (real time) it releases the targets every ``h_s`` of wall time instead, up to
the sim time extrapolated from the latest tick, as a motion-capture stream would: ``/clock`` can
then tick less often than every step.

Any other publisher of the same topics (motion capture) can replace it. Callbacks take one argument
(rclpy 7.1.6's EventsExecutor fails on two).
"""
from __future__ import annotations

import time
from typing import Any

from geometry_msgs.msg import PoseStamped
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from jaw_sim.model import ModelConfig
from jaw_tasks.core.tasks import BITE_CONSTRAINT, make_task
from jaw_tasks.ros.env import run_node
from jaw_tasks.ros.node_settings import StreamerSettings, TaskOptions
from jaw_tasks.ros.nodes.base import GraphNodeBase
from jaw_tasks.ros.qos import PUBLISHER_QOS, subscriber_qos
from jaw_tasks.wire import messages as m

#: Wall-clock period (s) of the check for subscribers before the first target goes out.
MATCH_PERIOD_S = 0.005


class TaskStreamerNode(GraphNodeBase):
    """Publishes a task's targets one step ahead of the simulator's clock (see the module doc)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('task_streamer', **kwargs)
        s = self.declare_settings(StreamerSettings)
        self.h_s, self.lookahead, self.pace, self.min_subscribers = s.h_s, s.lookahead_steps, s.pace, s.min_subscribers
        options = self.declare_settings(TaskOptions, 'task_options')
        self.task = make_task(s.task, self.declare_settings(ModelConfig, 'model'), **options.given())
        self.n_steps = self.task.n_steps(self.h_s)
        #: Clenches stream force targets (their model has the bite plane; the controller waits for them).
        self.streams_forces = self.task.is_clench
        self._sample_s = 0.0  # the last published sample
        self._samples = 0  # samples published after t_0
        self._released = self.lookahead - 1  # samples after t_0 that may go out (the ticks raise it)
        self._matched = False  # min_subscribers reached once: the stream runs from then on
        self._pose_pub = self.add_publisher(m.TARGET_POSE, PoseStamped, PUBLISHER_QOS)
        self.add_publisher(m.TARGET_FORCES, JointState, PUBLISHER_QOS)
        self.create_subscription(Clock, m.CLOCK, self.on_clock, subscriber_qos(True), raw=True)
        self._anchor: tuple[int, float] | None = None  # pace 'wall': latest tick (sim ns, monotonic s)
        steady = RosClock(clock_type=ClockType.STEADY_TIME)
        if self.pace == 'wall':
            self.create_timer(self.h_s, self.on_wall_tick, clock=steady)
        self._match_timer = self.create_timer(MATCH_PERIOD_S, self._flush, clock=steady)
        self.get_logger().info(f'waiting for {self.min_subscribers} subscriber(s) on {m.TARGET_POSE}')
        self._flush()

    @property
    def done(self) -> bool:
        """True once the targets of the task's last step (stamped t_n) are out."""
        return self._samples >= self.n_steps

    def _publish_pose(self, t_s: float) -> None:
        R, p = self.task.trajectory.pose_at(t_s)
        self.publish(m.TARGET_POSE, m.pose_cdr(R, p, m.to_ns(t_s)))

    def _publish_next(self) -> None:
        """Publish the pose and force targets one step after the last sample."""
        if self.done:
            return
        t_s = self._sample_s + self.h_s
        self._publish_pose(t_s)
        if self.streams_forces:
            forces = {BITE_CONSTRAINT: self.task.bite_target_N(t_s)}
            self.publish(m.TARGET_FORCES, m.forces_cdr(forces, m.to_ns(t_s)))
        self._sample_s = t_s
        self._samples += 1

    def on_clock(self, data: bytes) -> None:
        """At tick t_i, publish the targets up to t_(i + lookahead_steps) (none if they are out already).

        Raw subscription: only the stamp is needed, read from the CDR bytes. Pace ``'wall'``: the
        tick also anchors the wall-clock extrapolation of sim time.
        """
        t_ns = m.cdr_stamp_ns('rosgraph_msgs/msg/Clock', data) or 0
        self._anchor = t_ns, time.monotonic()
        self._release(t_ns)

    def on_wall_tick(self) -> None:
        """Pace ``'wall'``: publish the targets up to the extrapolated sim time + lookahead."""
        if self._anchor is not None:
            t_ns, at_s = self._anchor
            self._release(t_ns + round((time.monotonic() - at_s) * 1e9))

    def _release(self, t_ns: int) -> None:
        """Publish the targets up to step ``t_ns / h + lookahead_steps``."""
        self._released = max(self._released, round(t_ns * 1e-9 / self.h_s) + self.lookahead)
        self._flush()

    def _flush(self) -> None:
        """Publish the released targets, once ``min_subscribers`` have matched (t_0 first)."""
        if not self._matched:
            if self._pose_pub.get_subscription_count() < self.min_subscribers:
                return
            self._matched = True
            self.destroy_timer(self._match_timer)
            self._publish_pose(0.0)
        while not self.done and self._samples < self._released:
            self._publish_next()


def main(args: list[str] | None = None) -> int:
    """``ros2 run jaw_lab task_streamer [--ros-args --params-file config/task_streamer.yaml]``."""
    return run_node(TaskStreamerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
