"""ROS 2 node ``inverse_controller``: the tracking QP of :mod:`jaw_inverse.controller` behind topics.

Inputs: ``/jaw/state`` (the state at ``t_i``), ``/jaw/target_pose`` and
``/jaw/target_constraint_forces`` (targets, stamped with the time they are for). Outputs:
``/jaw/activations`` and ``/jaw/inverse/diagnostics``, stamped ``t_i``.

The targets are paired with the states by :class:`jaw_tasks.core.target_pairing.StampedTargets`
(the rules are in its module doc). Lock-step (default): answers the state at ``t_i`` once it holds
the pose samples stamped ``t_i`` and ``t_{i+1}`` and, if its model has a bite plane, the force
target stamped ``t_{i+1}``; the frame target is then exactly the library's. Force targets act on
bite planes only, so without one no force target is awaited, and one that arrives is an error (the
streamer publishes them only for a model with a bite plane). Real time: answers the newest state at
once with the latest targets; any publisher of ``/jaw/target_pose`` (motion capture) works.

**The newest state only** (:class:`jaw_tasks.core.state_answers.StateAnswers`): in real time the
state reader keeps one message (a newer state replaces one not yet taken), a state not newer than
the newest seen is dropped, and the counts (``states_sent``, ``states_answered``,
``states_dropped``, ``answer_rate``) go with every answer's diagnostics. In lock-step every state is
answered in order (the same counts, nothing dropped).

**A stop is published**: every failure (a failed solve, the plausibility monitor, a refused force
target, too many bad frames) ends with an ERROR on ``/jaw/inverse/diagnostics`` naming it, stamped
with the state it stopped at; the simulator reads it and stops too.
Every target frame is checked (:class:`jaw_tasks.wire.validation.TargetPoseGuard`): a bad one is
rejected with a warning, counted (``rejected_frames`` in the diagnostics, WARN) and the previous
target held; more than ``max_bad_target_frames`` in a row end the run.

The targets are not dispatched one message at a time: they wait in polled subscriptions
(:class:`jaw_tasks.ros.polled.PolledReaders`) and are taken when a state arrives, so a target stream
costs the controller nothing between states. While a lock-step state waits for targets that have
not arrived, they are taken again every ``TARGET_RETRY_S`` of wall time.

With ``target_stream``, each answer is for the step at which its activations will be applied
(``stream.compensate_latency``, :class:`jaw_tasks.core.latency.AnswerAhead`: a known
``stream.actuation_delay_steps`` and, with ``stream.measure_latency``, the lag measured in real
time): the state there is predicted with the controller's model and that step's target tracked;
the answer is still stamped with its state's time.

**The chase time follows the stream rate**: in real time with ``target_stream`` and
``controller.chase_time_s: 0`` (one step), the QP is rebuilt once the stream's sample interval is
measured (:attr:`jaw_tasks.core.target_stream.TargetStream.interval_s`) with that interval as its
chase time (``chase_time_s`` in the diagnostics): at one step, a 1 ms chase of a 15 ms stream asks
for each sample's correction within one step.

``controller.*`` parameters can change while running (validated; the QP is rebuilt). Every
callback takes one argument (rclpy 7.1.6's EventsExecutor fails on two).
"""
from __future__ import annotations

import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from sensor_msgs.msg import JointState

from jaw_inverse.errors import InverseError, TargetError
from jaw_inverse.extended import make_controller
from jaw_inverse.settings import ControllerConfig
from jaw_sim.errors import ConfigError
from jaw_sim.model import BITE_PLANES, ModelConfig, build_model
from jaw_sim.state import JawState
from jaw_tasks.core.plausibility import PlausibilityError
from jaw_tasks.core.state_answers import StateAnswers
from jaw_tasks.core.target_pairing import StampedTargets
from jaw_tasks.ros.env import run_node
from jaw_tasks.ros.node_settings import ControllerSettings
from jaw_tasks.ros.nodes.base import GraphNodeBase
from jaw_tasks.ros.parameters import config_from_parameters
from jaw_tasks.ros.qos import PUBLISHER_QOS, subscriber_qos
from jaw_tasks.ros.stream_parameters import declare_stream_targeting
from jaw_tasks.wire import messages as m
from jaw_tasks.wire.diagnostics import controller_diagnostics_cdr
from jaw_tasks.wire.validation import (
    MessageRejectedError,
    TargetPoseGuard,
    check_state,
)

#: Wall time between takes of the targets while a state waits for them, s.
TARGET_RETRY_S = 1e-4


class InverseControllerNode(GraphNodeBase):
    """Computes activations for each published state (see the module doc)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('inverse_controller', **kwargs)
        s = self.declare_settings(ControllerSettings)
        self.h_s, self.lock_step = s.h_s, s.lock_step
        self.model = build_model(self.declare_settings(ModelConfig, 'model'))
        config = self.declare_settings(ControllerConfig, 'controller', read_only=False)
        self.controller = make_controller(self.model, self.h_s, config)
        self.controller.warm_up()  # compile before the graph starts: the first answer is then on time
        #: ``target_stream``: targets interpolated from a sampled stream (motion capture) at its own rate.
        self.stream, self.ahead = declare_stream_targeting(self, self.model, self.h_s, self.lock_step,
                                                           s.target_stream)
        #: Real time, a stream, chase time one step: the chase time becomes the measured sample interval.
        self.chase_follows_stream = self.stream is not None and not self.lock_step
        #: Lock-step: wait for a force target each step (the model has a bite plane to apply it to).
        self.awaits_force_targets = any(name in BITE_PLANES for name in self.model.constraint_names)
        self.targets = StampedTargets(self.h_s, lock_step=self.lock_step, awaits_forces=self.awaits_force_targets)
        self._pose_guard = TargetPoseGuard(s.max_bad_target_frames)
        self._rejection = ''  # the last rejection since the previous answer (WARN in its diagnostics)
        self.held_steps = self.failed_steps = 0
        self._force_names: tuple[str, ...] = ()  # those of the last force target (the decoder's fast path)
        self._state: tuple[int, JawState] | None = None
        self.answers = StateAnswers(self.h_s)
        self._state_ns = 0  # stamp of the newest state (that of a stop)
        qos = subscriber_qos(self.lock_step)
        # real time: only the newest state is kept (a newer one replaces one not yet taken)
        self.create_subscription(Odometry, m.STATE, self.on_state, qos if self.lock_step else
                                 subscriber_qos(False, depth=1), raw=True)
        self.readers.subscribe(m.TARGET_POSE, PoseStamped, qos)
        self.readers.subscribe(m.TARGET_FORCES, JointState, qos)
        self._retry = self.create_timer(TARGET_RETRY_S, self._answer, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._retry.cancel()  # runs only while a state waits for its targets
        self.add_publisher(m.ACTIVATIONS, JointState, PUBLISHER_QOS)
        self.add_publisher(m.DIAGNOSTICS, DiagnosticArray, PUBLISHER_QOS)
        self.add_on_set_parameters_callback(self._on_set)

    def _on_set(self, params: list[Any]) -> SetParametersResult:
        """Validate changed ``controller.*`` values with the library and rebuild the QP."""
        changed = {p.name: p.value for p in params if p.name.startswith('controller.')}
        if not changed:
            return SetParametersResult(successful=True)
        try:
            self._rebuild(config_from_parameters(self, 'controller', ControllerConfig, changed))
        except (ConfigError, InverseError) as err:
            return SetParametersResult(successful=False, reason=str(err))
        return SetParametersResult(successful=True)

    def _rebuild(self, config: ControllerConfig) -> None:
        """A new QP with ``config`` (chase time: the stream's interval if it follows it), from the last activations."""
        controller = make_controller(self.model, self.h_s, config)
        controller.reset(self.controller.previous_activations)
        self.controller = controller
        self._follow_stream_interval()

    def _follow_stream_interval(self) -> None:
        """Real time with chase time 0: once the stream's interval is measured, it is the chase time (set in place).

        A QP rebuild here stalled the first real-time steps for tens of ms: per node the monitor
        stopped the sydney recording at 0.08 s.
        """
        interval = self.stream.stream.interval_s if self.stream is not None else None
        if self.chase_follows_stream and interval is not None and self.controller.config.chase_time_s == 0:
            self.controller.set_chase_time(interval)

    def on_state(self, data: bytes) -> None:
        """Keep the state; answer it when the targets are there (a bad state is rejected with a warning)."""
        try:
            state = check_state(data, self.model.com_body_m)
        except MessageRejectedError as err:
            self.get_logger().warning(f'rejected {err}')
            return
        if not self.answers.offer(state[0] * 1e-9):  # stale: an answer to it would come too late
            return
        self._state, self._state_ns = state, state[0]
        if self.ahead is not None:
            self.ahead.state_received(self._state[0] * 1e-9, time.monotonic())
        self._answer()

    def _take_targets(self) -> None:
        """Put the targets that arrived into :attr:`targets` or the sampled :attr:`stream`.

        A refused force target, or too many bad pose frames in a row, is the node's error.
        """
        for _, data in self.readers.take(m.TARGET_POSE):
            checked = self._pose_guard.check(data)
            if checked.rejection is not None:
                self._reject(str(checked.rejection))
            if checked.pose is None:
                continue
            if self.stream is not None:
                if checked.rejection is None:  # a stream interpolates its own samples: a held one adds nothing
                    self.stream.stream.add(checked.pose.t_ns * 1e-9, checked.pose.R, checked.pose.p_m)
            else:
                self.targets.add_pose(*checked.pose)
        for _, data in self.readers.take(m.TARGET_FORCES):
            t_ns, forces = m.forces_from_cdr(data, self._force_names)
            try:
                self.targets.add_forces(t_ns, forces)
            except TargetError as err:
                self.fail(str(err))
                return
            self._force_names = tuple(forces)
        self._follow_stream_interval()

    @property
    def rejected_frames(self) -> int:
        """Target-pose frames rejected so far (:class:`jaw_tasks.wire.validation.TargetPoseGuard`)."""
        return self._pose_guard.rejected

    def _reject(self, reason: str) -> None:
        """Warn of a rejected target frame; past ``max_bad_target_frames`` in a row, end the run."""
        self._rejection = reason
        self.get_logger().warning(f'rejected {reason}; previous target held ({self.rejected_frames} rejected)')
        if self._pose_guard.exhausted:
            self.fail(f'{self._pose_guard.consecutive} bad frames in a row on {m.TARGET_POSE} (limit '
                      f'max_bad_target_frames = {self._pose_guard.max_consecutive}); last: {reason}')

    def _answer(self) -> None:
        """Compute and publish the activations of the current state if its targets are complete.

        Takes the targets first; while they are incomplete the retry timer calls this again.
        """
        if self._state is not None and not self.done:
            self._take_targets()
        if self._state is None or self.done:  # nothing to answer; a refused force target or too many bad frames
            self._retry.cancel()
            return
        t_ns, state = self._state
        ahead = self.ahead.steps_ahead() if self.ahead is not None else 0
        target = (self.stream.target(t_ns * 1e-9 + ahead * self.h_s) if self.stream is not None
                  else self.targets.target_for(t_ns))
        if target is None:
            if self._retry.is_canceled():
                self._retry.reset()
            return
        self._retry.cancel()
        self._state = None
        names = self.model.constraint_names
        try:
            if self.stream is not None:
                target = self.stream.guarded(state, target)  # PlausibilityError: the monitor stops the run
            seen = self.ahead.predict(state, ahead) if ahead and self.ahead is not None else state
            control = self.controller.compute(seen, target)
        except (InverseError, PlausibilityError) as err:
            self.failed_steps += 1
            self.fail(f't = {state.t_s:.6f} s: {err}')
            return
        self.held_steps += control.held
        self.publish(m.ACTIVATIONS, m.activations_cdr(self.model.activation_names, control.activations, t_ns))
        self.answers.answered()
        warn, extra = self.stream.diagnostics() if self.stream is not None else (False, {})
        extra.update(self.answers.diagnostics())
        if self.stream is not None:
            extra['chase_time_s'] = repr(self.controller.config.chase_time_s or self.h_s)
        if self.ahead is not None and self.stream is not None:
            self.ahead.answered(t_ns * 1e-9, control.activations, time.monotonic())
            extra.update(self.ahead.diagnostics())
        self.publish(m.DIAGNOSTICS, controller_diagnostics_cdr(
            control, t_ns, held_steps=self.held_steps, failed_steps=self.failed_steps, constraint_names=names,
            rejected_frames=self.rejected_frames, rejection=self._rejection, extra=extra, warn=warn))
        self._rejection = ''

    def fail(self, error: str) -> None:
        """Stop on ``error``; the first one is published as an ERROR stamped with the newest state (the stop)."""
        first = self.error is None
        super().fail(error)
        if first:
            self.publish(m.DIAGNOSTICS, controller_diagnostics_cdr(
                None, self._state_ns, held_steps=self.held_steps, failed_steps=self.failed_steps,
                constraint_names=self.model.constraint_names, error=error, rejected_frames=self.rejected_frames,
                extra=self.answers.diagnostics()))


def main(args: list[str] | None = None) -> int:
    """``ros2 run jaw_lab inverse_controller [--ros-args --params-file config/inverse_controller.yaml]``."""
    return run_node(InverseControllerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
