"""ROS 2 node ``simulator``: steps the jaw model and publishes ``/clock`` and the state topics.

Lock-step (``lock_step: true``, default): publishes ``/jaw/state`` at ``t_i`` and steps when the
``/jaw/activations`` stamped ``t_i`` arrive (none within ``activation_timeout_s`` is an error). Real
time: steps on the wall clock; a due step waits up to ``realtime_wait_s`` for its answer, then holds
the previous activations, counted and marked on ``/jaw/simulator/late_steps``. The logic is in library
classes: :class:`jaw_tasks.core.pacing.StepPacer` (when to step),
:class:`jaw_tasks.core.latency.ActuationDelay` (``actuation_delay_steps``, a known delay in lock-step) and
:class:`jaw_tasks.core.diagnostics_periods.DiagnosticsPeriods` (``/jaw/simulator/diagnostics`` every
``diagnostics_period_s``, at the end and on an error). Topics and parameters: ``docs/nodes.md``.

**A stop stops it.** The simulator reads the controller's ``/jaw/inverse/diagnostics`` (polled,
the newest only): an ERROR there is the controller's (or its plausibility monitor's) stop. It is
looked for before every step that would hold the previous activations (real time) and by the
watchdog every ``WATCHDOG_PERIOD_S`` (while a step waits for its answer; in lock-step no step is
taken without one anyway), so no step is taken once the stop has arrived: the simulator stops
with ``stopped_at_s`` and the reason.
Every ending (finished, failed, stopped, interrupted) publishes a final
``/jaw/simulator/diagnostics`` with ``final: true`` and ``ending``.
Every callback takes one argument (rclpy 7.1.6's EventsExecutor fails on two).
"""
from __future__ import annotations

import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState, TimeReference

from jaw_sim.errors import SimulationError
from jaw_sim.fused import FusedSimulator
from jaw_sim.model import ModelConfig, build_model
from jaw_tasks.core.diagnostics_periods import DiagnosticsPeriods
from jaw_tasks.core.latency import ActuationDelay
from jaw_tasks.core.pacing import Answer, StepPacer
from jaw_tasks.core.postures import posture
from jaw_tasks.ros.env import run_node
from jaw_tasks.ros.node_settings import SimulatorSettings
from jaw_tasks.ros.nodes.base import GraphNodeBase
from jaw_tasks.ros.nodes.simulator_markers import SimulatorMarkers
from jaw_tasks.ros.qos import PUBLISHER_QOS, subscriber_qos
from jaw_tasks.wire import messages as m
from jaw_tasks.wire.cdr import CdrError
from jaw_tasks.wire.diagnostics import ERROR, OK, WARN, diagnostics_cdr, diagnostics_from_cdr

#: Real time: wall-clock ticks per step (see :class:`jaw_tasks.core.pacing.StepPacer`).
REALTIME_TICKS_PER_STEP = 4
#: Wall-clock period of the start and lock-step timeout checks, s.
WATCHDOG_PERIOD_S = 0.02


class SimulatorNode(GraphNodeBase):
    """The patient: a :class:`jaw_sim.fused.FusedSimulator` behind ROS topics (see the module doc)."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__('simulator', **kwargs)
        self.settings = s = self.declare_settings(SimulatorSettings)
        self.h_s, self.lock_step, self.min_subscribers = s.h_s, s.lock_step, s.min_subscribers
        self._clock_every = max(1, round(s.clock_period_s / s.h_s))
        self._diagnostics_every = max(1, round(s.diagnostics_period_s / s.h_s)) if s.diagnostics_period_s > 0 else 0
        self._late_published = 0  # late steps published on /jaw/simulator/late_steps
        self.periods = DiagnosticsPeriods(s.lock_step)
        self.model = build_model(self.declare_settings(ModelConfig, 'model'))
        start = posture(s.initial_posture, self.model.config).state(self.model)
        self.simulator = FusedSimulator(self.model, s.h_s, start)
        self.simulator.warm_up()  # compile before the graph starts (real time: no late first steps)
        self.n_steps = round(s.duration_s / s.h_s) if s.duration_s > 0 else None
        self._created_at = time.monotonic()
        self.pacer = StepPacer(s.h_s, lock_step=s.lock_step, realtime_wait_s=s.realtime_wait_s,
                               timeout_s=s.activation_timeout_s, now_s=self._created_at)
        for topic, cls in ((m.CLOCK, ClockMsg), (m.STATE, Odometry), (m.MUSCLES, JointState),
                           (m.CONSTRAINT_FORCES, JointState), (m.SIM_DIAGNOSTICS, DiagnosticArray),
                           (m.SIM_LATE_STEPS, TimeReference)):
            self.add_publisher(topic, cls, PUBLISHER_QOS)
        self._sub = self.create_subscription(JointState, m.ACTIVATIONS, self.on_activations,
                                             subscriber_qos(s.lock_step), raw=True)
        self.readers.subscribe(m.DIAGNOSTICS, DiagnosticArray, subscriber_qos(s.lock_step, depth=1))
        #: Why the graph stopped this simulator before its end (the controller's stop), or None.
        self.stop_reason: str | None = None
        self._final_published = False
        self._activations = np.zeros(self.model.n_activations)
        self._activations_ns = -1  # stamp of the activations kept (-1: none received)
        self._delay = ActuationDelay(s.actuation_delay_steps, self._activations) if s.actuation_delay_steps else None
        self.markers = (SimulatorMarkers(self, self.model, s.marker_rate_hz, s.marker_fragment_triangles, s.lock_step)
                        if s.marker_rate_hz > 0 else None)
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self._started = False
        self._watchdog = self.create_timer(WATCHDOG_PERIOD_S, self.on_watchdog, clock=self._wall)
        self.add_on_set_parameters_callback(self._on_set)
        self.get_logger().info(f'waiting for a controller on {m.ACTIVATIONS} and {self.min_subscribers} '
                               f'subscriber(s) on {m.STATE}')

    @property
    def steps(self) -> int:
        """Steps taken."""
        return self.pacer.steps

    @property
    def late_steps(self) -> int:
        """Real time: steps taken without fresh activations."""
        return self.pacer.late_steps

    @property
    def done(self) -> bool:
        """True after ``duration_s``, an error or the controller's stop."""
        return (self.error is not None or self.stop_reason is not None
                or (self.n_steps is not None and self.steps >= self.n_steps))

    def _on_set(self, params: list) -> object:
        from rcl_interfaces.msg import SetParametersResult  # noqa: PLC0415
        for p in params:
            if p.name == 'activation_timeout_s':
                self.pacer.timeout_s = p.value
        return SetParametersResult(successful=True)

    def fail(self, error: str) -> None:
        """Stop on ``error``: log it and publish it as an ERROR diagnostic."""
        super().fail(error)
        self._publish_final(ERROR, error, 'failed')

    def _diagnostics(self, level: int, message: str, ending: str = '') -> bytes:
        values = self.periods.values(self.pacer, time.monotonic())
        if ending:
            values.update(final=True, ending=ending, stopped_at_s=repr(self.simulator.state.t_s))
        return diagnostics_cdr('simulator', level, message, m.to_ns(self.simulator.state.t_s), values)

    def _publish_final(self, level: int, message: str, ending: str) -> None:
        """The final ``/jaw/simulator/diagnostics`` (once): ``final``, ``ending`` and the time stepped to."""
        if not self._final_published:
            self._final_published = True
            self.publish(m.SIM_DIAGNOSTICS, self._diagnostics(level, message, ending))

    def controller_stopped(self) -> bool:
        """Whether the controller has stopped (an ERROR on its diagnostics); then this simulator stops too."""
        taken = self.readers.take(m.DIAGNOSTICS)
        if not taken:
            return False
        status = diagnostics_from_cdr(taken[-1][1])
        if status.level != ERROR:
            return False
        self.stop_reason = f'the controller stopped: {status.message}'
        self.get_logger().warning(f'stopped at t = {self.simulator.state.t_s:.6f} s: {self.stop_reason}')
        self._publish_final(ERROR, f'stopped: {self.stop_reason}', 'stopped')
        return True

    def finish(self) -> None:
        """Publish the final diagnostics if no ending did (the graph was stopped: interrupted), then wait for acks."""
        if not self._final_published and self._started and not self.controller_stopped():
            self._publish_final(WARN, f'stopped at t = {self.simulator.state.t_s:.6f} s before the end: the graph '
                                      'was stopped (interrupted or ended by the runner)', 'interrupted')
        super().finish()

    def _periodic_diagnostics(self) -> None:
        """Every ``diagnostics_period_s`` of sim time: the counters so far (WARN if the period had late steps)."""
        late = self.periods.late_in_period(self.pacer, time.monotonic())
        self.publish(m.SIM_DIAGNOSTICS, self._diagnostics(
            WARN if late else OK, f'running: {late} late step(s) in the last period' if late else 'running'))

    def _publish_state(self) -> None:
        """Publish /jaw/state and /clock at the current time (the state first: the controller must answer it)."""
        t_ns = m.to_ns(self.simulator.state.t_s)
        self.pacer.state_sent(time.monotonic())
        self.publish(m.STATE, m.odometry_cdr(self.simulator.state, self.model.com_body_m, t_ns))
        if self.steps % self._clock_every == 0:
            self.publish(m.CLOCK, m.clock_cdr(t_ns))

    def _step(self) -> None:
        """One step with the current activations; publish what happened, then the next state."""
        try:
            record = self.simulator.step(self._activations)
        except SimulationError as err:
            self.fail(str(err))
            return
        self.pacer.stepped(time.monotonic())
        if not self.done:
            self._publish_state()
        t_ns = m.to_ns(record.t_s)
        if self.pacer.late_steps != self._late_published:  # this step held the previous activations
            self._late_published = self.pacer.late_steps
            self.publish(m.SIM_LATE_STEPS, m.late_step_cdr(t_ns, self._activations_ns))
        self.publish(m.MUSCLES, m.muscles_cdr(record, self.model.line_names, t_ns))
        self.publish(m.CONSTRAINT_FORCES, m.constraints_cdr(record, self.model.constraint_names, t_ns))
        if self.markers:
            self.markers.on_step(record, t_ns)
        if self.done:
            self._publish_final(OK, 'finished', 'finished')
        elif self._diagnostics_every and self.steps % self._diagnostics_every == 0:
            self._periodic_diagnostics()

    def on_activations(self, data: bytes) -> None:
        """Keep the activations; step if the pacer says so (they answer the current state and it is due)."""
        try:
            t_ns, a = m.activations_from_cdr(data, self.model.activation_names)
        except (ValueError, CdrError) as err:
            self.fail(str(err))
            return
        if self.done:
            return
        answer = self.pacer.on_answer(time.monotonic(), t_ns == m.to_ns(self.simulator.state.t_s))
        if answer is not Answer.IGNORE:
            self._activations = a if self._delay is None else self._delay.push(a)
            self._activations_ns = t_ns
        if answer is Answer.STEP:
            self._step()

    def _ready(self) -> bool:
        """Controller and state subscribers matched (lock-step with markers: a target pose received)."""
        return (self._sub.get_publisher_count() > 0
                and self._pubs[m.STATE].get_subscription_count() >= self.min_subscribers
                and (not self.lock_step or self.markers is None or self.markers.has_target()))

    def _start(self) -> None:
        self._started = True
        if self.markers:
            self.markers.publish_static()
        self._publish_state()
        if not self.lock_step:  # the watchdog goes on: it looks for a stop while a step waits for its answer
            self._ticks = self.create_timer(self.h_s / REALTIME_TICKS_PER_STEP, self.on_wall_tick, clock=self._wall)

    def on_watchdog(self) -> None:
        """Start when the graph is ready; then stop if the controller stopped; lock-step: fail on an overdue answer."""
        if self.done:
            return
        now = time.monotonic()
        if not self._started:
            if self._ready():
                self._start()
            elif now - self._created_at > self.settings.start_timeout_s:
                self.fail(f'no controller on {m.ACTIVATIONS}, fewer than {self.min_subscribers} subscribers '
                          f'on {m.STATE} or (lock-step with markers) no {m.TARGET_POSE} after start_timeout_s = '
                          f'{self.settings.start_timeout_s} s')
        elif self.controller_stopped():
            return
        elif self.lock_step and self.pacer.overdue(now):
            self.fail(f'lock-step: no {m.ACTIVATIONS} for t = {self.simulator.state.t_s:.6f} s within '
                      f'activation_timeout_s = {self.pacer.timeout_s} s')

    def on_wall_tick(self) -> None:
        """Real time: take the next step if the pacer says it is due (fresh, or late after the wait)."""
        if self.done:
            return
        now = time.monotonic()
        if self.pacer.overdue(now):
            self.fail(f'real time: no {m.ACTIVATIONS} for the first state within activation_timeout_s = '
                      f'{self.pacer.timeout_s} s')
        elif self.pacer.would_hold(now) and self.controller_stopped():
            return
        elif self.pacer.on_tick(now):
            self._step()


def main(args: list[str] | None = None) -> int:
    """``ros2 run jaw_lab simulator [--ros-args --params-file config/simulator.yaml]``."""
    return run_node(SimulatorNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
