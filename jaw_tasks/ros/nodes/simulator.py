"""ROS 2 node ``simulator``: steps the jaw model and publishes ``/clock`` and the state topics.

Lock-step (``lock_step: true``, default): publishes ``/jaw/state`` (and ``/clock``, every step or
every ``clock_period_s`` of sim time) at ``t_i``, then
steps only when ``/jaw/activations`` stamped ``t_i`` arrives; no answer within
``activation_timeout_s`` (wall clock) is an error (logged, ``/jaw/simulator/diagnostics`` ERROR,
non-zero exit). Real time (``lock_step: false``): steps on the wall clock; a due step waits up to
``realtime_wait_s`` for the answer to its state, then holds the previous activations and counts a
late step (``late_steps``); see :meth:`SimulatorNode.on_wall_tick`.

Every callback takes one argument (rclpy 7.1.6's EventsExecutor fails on two).
"""
from __future__ import annotations

import math
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from visualization_msgs.msg import MarkerArray

from jaw_sim.errors import SimulationError
from jaw_sim.meshes import load_model_mesh
from jaw_sim.model import ModelConfig, build_model
from jaw_sim.simulator import Simulator
from jaw_tasks.core.postures import POSTURES, posture
from jaw_tasks.ros.env import run_node, wait_for_acks
from jaw_tasks.ros.markers import FRAGMENT_MESH_NAME, MarkerBuilder, jaw_markers_cdr
from jaw_tasks.ros.parameters import declare_config, descriptor
from jaw_tasks.ros.polled import PolledReaders
from jaw_tasks.ros.qos import MARKER_QOS, PUBLISHER_QOS, subscriber_qos, time_msg
from jaw_tasks.wire import messages as m
from jaw_tasks.wire.cdr import CdrError
from jaw_tasks.wire.diagnostics import ERROR, OK, diagnostics_cdr
from jaw_tasks.wire.validation import TargetPoseGuard

#: Real time: wall-clock ticks per step (see SimulatorNode.on_wall_tick).
REALTIME_TICKS_PER_STEP = 4


class SimulatorNode(Node):
    """The patient: a :class:`jaw_sim.simulator.Simulator` behind ROS topics (see the module doc)."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__('simulator', **kwargs)  # type: ignore[arg-type]
        d = self.declare_parameter
        self.h_s = d('h_s', 1e-3, descriptor('time step, s', float_range=(1e-6, 0.01))).value
        start = d('initial_posture', 'REST', descriptor('start posture (at rest)', choices=POSTURES)).value
        self.duration_s = d('duration_s', 0.0, descriptor('sim time to run, s (0: until stopped)',
                                                          float_range=(0.0, 1e6))).value
        self.lock_step = d('lock_step', True, descriptor('step on activations (true) or on the wall clock')).value
        self.timeout_s = d('activation_timeout_s', 10.0, descriptor(
            'lock-step: wall time to wait for the activations of a step; real time: for the first answer, s',
            read_only=False,
            float_range=(1e-3, 3600.0))).value
        self.realtime_wait_s = d('realtime_wait_s', 1e-3, descriptor(
            'real time: how long a due step waits for the answer to its state (from the due time, or from '
            'when the state went out if later), s; then it holds the previous activations (a late step)',
            float_range=(0.0, 1.0))).value
        self.start_timeout_s = d('start_timeout_s', 60.0, descriptor(
            'wall time to wait for the controller and subscribers before the first step, s',
            float_range=(0.0, 3600.0))).value
        self.min_subscribers = d('min_subscribers', 1, descriptor(
            'matched /jaw/state subscribers required before the first step', int_range=(0, 100))).value
        clock_period_s = d('clock_period_s', 0.0, descriptor(
            'sim time between /clock messages, s (0: every step); a lock-step task streamer must look at least '
            'this far ahead', float_range=(0.0, 1.0))).value
        self._clock_every = max(1, round(clock_period_s / self.h_s))
        marker_hz = d('marker_rate_hz', 30.0, descriptor('/jaw/markers rate in sim time, Hz (0: off)',
                                                         float_range=(0.0, 1000.0))).value
        triangles = d('marker_fragment_triangles', 1500, descriptor('triangles of the fragment marker mesh',
                                                                    int_range=(4, 100000))).value
        self.model = build_model(declare_config(self, 'model', ModelConfig))
        self.simulator = Simulator(self.model, self.h_s, posture(start, self.model.config).state(self.model))
        self.simulator.warm_up()  # compile before the graph starts (real time: no late first steps)
        self.n_steps = round(self.duration_s / self.h_s) if self.duration_s > 0 else None
        self.steps = self.late_steps = 0
        self.error: str | None = None
        self.published: dict[str, int] = {}
        qos = PUBLISHER_QOS
        self._pubs = {name: self.create_publisher(cls, name, qos) for name, cls in (
            (m.CLOCK, ClockMsg), (m.STATE, Odometry), (m.MUSCLES, JointState), (m.CONSTRAINT_FORCES, JointState),
            (m.SIM_DIAGNOSTICS, DiagnosticArray))}
        self._sub = self.create_subscription(JointState, m.ACTIVATIONS, self.on_activations,
                                             subscriber_qos(self.lock_step), raw=True)
        self._activations = np.zeros(self.model.n_activations)
        self._fresh = False
        self._marker_period_ns = round(1e9 / marker_hz) if marker_hz > 0 else 0
        self._next_marker_ns = 0
        if self._marker_period_ns:
            incisor = self.model.body_points_m[self.model.point_index('lower_incisor')]
            self._markers = MarkerBuilder(self.model.line_names, target_axes_origin_m=incisor,
                                          fragment_mesh=load_model_mesh(FRAGMENT_MESH_NAME, triangles))
            self._pubs[m.MARKERS] = self.create_publisher(MarkerArray, m.MARKERS, MARKER_QOS)
            static_qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                    durability=DurabilityPolicy.TRANSIENT_LOCAL)
            self._static_pub = self.create_publisher(MarkerArray, m.MARKERS, static_qos)
            self._target_pose: tuple[np.ndarray, np.ndarray] | None = None
            self._marker_guard = TargetPoseGuard()
            # the latest target, taken when a frame is drawn (polled: the stream costs nothing between
            # frames); transient local in lock-step, where the start waits for one (_ready), so the
            # first frame has a target too
            self._targets = PolledReaders(self)
            self._targets.subscribe(m.TARGET_POSE, PoseStamped, subscriber_qos(self.lock_step, depth=1))
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self._started = False
        self._start_wall: float | None = None  # real time: the wall clock starts at the first answer
        self._first_step_wall = 0.0  # wall time (monotonic, s) of the first step
        self._created_at = self._waiting_since = time.monotonic()  # _waiting_since: the current state went out
        self._watchdog = self.create_timer(0.02, self.on_watchdog, clock=self._wall)
        self.add_on_set_parameters_callback(self._on_set)
        self.get_logger().info(f'waiting for a controller on {m.ACTIVATIONS} and {self.min_subscribers} '
                               f'subscriber(s) on {m.STATE}')

    @property
    def done(self) -> bool:
        """True after ``duration_s`` or an error."""
        return self.error is not None or (self.n_steps is not None and self.steps >= self.n_steps)

    def _on_set(self, params: list) -> object:
        from rcl_interfaces.msg import SetParametersResult  # noqa: PLC0415
        for p in params:
            if p.name == 'activation_timeout_s':
                self.timeout_s = p.value
        return SetParametersResult(successful=True)

    def _publish(self, topic: str, msg: object) -> None:
        self._pubs[topic].publish(msg)
        self.published[topic] = self.published.get(topic, 0) + 1

    def _fail(self, error: str) -> None:
        self.error = error
        self.get_logger().error(error)
        self._publish(m.SIM_DIAGNOSTICS, self._diagnostics(ERROR, error))

    def _diagnostics(self, level: int, message: str) -> bytes:
        stepping_s = time.monotonic() - self._first_step_wall if self.steps else 0.0
        values = {'steps': self.steps, 'late_steps': self.late_steps, 'lock_step': self.lock_step,
                  'stepping_wall_time_s': repr(stepping_s)}
        return diagnostics_cdr('simulator', level, message, m.to_ns(self.simulator.state.t_s), values)

    def _publish_state(self) -> None:
        """Publish /jaw/state and /clock at the current time (the state first: the controller must answer it)."""
        t_ns = m.to_ns(self.simulator.state.t_s)
        self._waiting_since = time.monotonic()
        self._publish(m.STATE, m.odometry_cdr(self.simulator.state, self.model.com_body_m, t_ns))
        if self.steps % self._clock_every == 0:
            self._publish(m.CLOCK, m.clock_cdr(t_ns))

    def _step(self) -> None:
        """One step with the current activations; publish what happened, then the next state."""
        try:
            record = self.simulator.step(self._activations)
        except SimulationError as err:
            self._fail(str(err))
            return
        if self.steps == 0:
            self._first_step_wall = time.monotonic()
        self.steps += 1
        self._fresh = False
        if not self.done:
            self._publish_state()
        t_ns = m.to_ns(record.t_s)
        self._publish(m.MUSCLES, m.muscles_cdr(record, self.model.line_names, t_ns))
        self._publish(m.CONSTRAINT_FORCES, m.constraints_cdr(record, self.model.constraint_names, t_ns))
        if self._marker_period_ns and t_ns >= self._next_marker_ns:
            self._next_marker_ns += self._marker_period_ns
            self._publish(m.MARKERS, jaw_markers_cdr(self._markers, self.model, record, t_ns,
                                                       self._latest_target_pose()))
        if self.done:
            self._publish(m.SIM_DIAGNOSTICS, self._diagnostics(OK, 'finished'))

    def on_activations(self, data: bytes) -> None:
        """Store the activations; step if they answer the current state (real time: once it is due)."""
        try:
            t_ns, a = m.activations_from_cdr(data, self.model.activation_names)
        except (ValueError, CdrError) as err:
            self._fail(str(err))
            return
        current = t_ns == m.to_ns(self.simulator.state.t_s)
        if self.lock_step and not current or self.done:
            return
        self._activations, self._fresh = a, current
        if not self.lock_step and self._start_wall is None and current:
            self._start_wall = time.monotonic() - self.h_s  # the wall clock starts with step 0, now
        if self.lock_step or (current and time.monotonic() >= self._due_s()):
            self._step()  # real time: the answer came after its step was due; take it at once

    def _latest_target_pose(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The latest target pose for the marker triad (None before the first)."""
        for _, data in self._targets.take(m.TARGET_POSE):
            pose = self._marker_guard.check(data).pose  # a bad frame: the previous target (the controller warns)
            if pose is not None:
                self._target_pose = pose.R, pose.p_m
        return self._target_pose

    def _ready(self) -> bool:
        """Controller and state subscribers matched (lock-step with markers: a target pose received)."""
        return (self._sub.get_publisher_count() > 0
                and self._pubs[m.STATE].get_subscription_count() >= self.min_subscribers
                and (not self.lock_step or not self._marker_period_ns or self._latest_target_pose() is not None))

    def _start(self) -> None:
        self._started = True
        if self._marker_period_ns:
            self._static_pub.publish(self._markers.static_markers(time_msg(0)))
            self.published[m.MARKERS] = self.published.get(m.MARKERS, 0) + 1
        self._publish_state()
        if not self.lock_step:
            self._watchdog.cancel()
            self._watchdog = self.create_timer(self.h_s / REALTIME_TICKS_PER_STEP, self.on_wall_tick,
                                               clock=self._wall)

    def on_watchdog(self) -> None:
        """Start when the graph is ready; in lock-step, fail when an answer is overdue."""
        if self.done:
            return
        now = time.monotonic()
        if not self._started:
            if self._ready():
                self._start()
            elif now - self._created_at > self.start_timeout_s:
                self._fail(f'no controller on {m.ACTIVATIONS}, fewer than {self.min_subscribers} subscribers '
                           f'on {m.STATE} or (lock-step with markers) no {m.TARGET_POSE} after start_timeout_s = '
                           f'{self.start_timeout_s} s')
        elif now - self._waiting_since > self.timeout_s:
            self._fail(f'lock-step: no {m.ACTIVATIONS} for t = {self.simulator.state.t_s:.6f} s within '
                       f'activation_timeout_s = {self.timeout_s} s')

    def _due_s(self) -> float:
        """Real time: wall time (monotonic, s) at which the next step is due (never before the first answer)."""
        return math.inf if self._start_wall is None else self._start_wall + (self.steps + 1) * self.h_s

    def on_wall_tick(self) -> None:
        """Real time: take the next step once due, with fresh activations or, after the wait, late.

        Step ``i`` is due at ``start + (i + 1) h``, where step 0 is due when the first answer
        arrives (start-up and the first answer's latency are not counted against the graph). With
        the answer to the current state already there, it is taken at the first tick after that;
        an answer that arrives later takes it at once (:meth:`on_activations`). Without an answer
        the step waits ``realtime_wait_s`` (from the due time, or from when the state went out if
        that was later), then holds the previous activations and counts as late. One step per
        tick, never a burst: rclpy's EventsExecutor runs a due timer before messages already
        queued, so a burst would step past answers that have arrived.
        """
        if self.done:
            return
        now, due = time.monotonic(), self._due_s()
        if self._start_wall is None and now - self._waiting_since > self.timeout_s:
            self._fail(f'real time: no {m.ACTIVATIONS} for the first state within activation_timeout_s = '
                       f'{self.timeout_s} s')
            return
        if now >= due and (self._fresh or now >= max(due, self._waiting_since) + self.realtime_wait_s):
            self.late_steps += not self._fresh
            self._step()

    def finish(self) -> None:
        """Wait until subscribers have acknowledged every published message."""
        wait_for_acks(list(self._pubs.values()))

    def destroy_node(self) -> None:
        """Destroy the polled target subscription too."""
        if self._marker_period_ns:
            self._targets.destroy()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """``ros2 run jaw_lab simulator [--ros-args --params-file config/simulator.yaml]``."""
    return run_node(SimulatorNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
