"""ROS 2 node ``inverse_controller``: the tracking QP of :mod:`jaw_inverse.controller` behind topics.

Inputs: ``/jaw/state`` (the state at ``t_i``), ``/jaw/target_pose`` and
``/jaw/target_constraint_forces`` (targets, stamped with the time they are for). Outputs:
``/jaw/activations`` and ``/jaw/inverse/diagnostics``, stamped ``t_i``.

Lock-step (default): answers the state at ``t_i`` once it holds the pose samples stamped ``t_i``
and ``t_{i+1}`` and, if its model has a bite plane, the force target stamped ``t_{i+1}``; the frame
target is then exactly the library's (:func:`jaw_inverse.targets.frame_target_between` over ``h``).
Force targets act on bite planes only, so without one no force target is awaited, and one that
arrives is an error (the streamer publishes them only for a model with a bite plane). Real time:
answers every state at once with the latest pose, the velocity of the two latest samples (their
stamps give ``dt``) and the latest force target; any publisher of ``/jaw/target_pose`` (motion
capture) works.

The targets are not dispatched one message at a time: they wait in polled subscriptions
(:class:`jaw_tasks.ros.polled.PolledReaders`) and are taken when a state arrives, so a target stream
costs the controller nothing between states. While a lock-step state waits for targets that have
not arrived, they are taken again every ``TARGET_RETRY_S`` of wall time.

``controller.*`` parameters can change while running (validated; the QP is rebuilt). Every
callback takes one argument (rclpy 7.1.6's EventsExecutor fails on two).
"""
from __future__ import annotations

from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import JointState

from jaw_inverse.controller import TrackingController
from jaw_inverse.errors import InverseError
from jaw_inverse.settings import ControllerConfig
from jaw_inverse.targets import StepTarget, frame_target_between
from jaw_sim.errors import ConfigError
from jaw_sim.model import BITE_PLANES, ModelConfig, build_model
from jaw_sim.state import JawState
from jaw_tasks.core.plausibility import PlausibilityError
from jaw_tasks.ros.env import run_node, wait_for_acks
from jaw_tasks.ros.parameters import config_from_parameters, declare_config, descriptor
from jaw_tasks.ros.polled import PolledReaders
from jaw_tasks.ros.qos import PUBLISHER_QOS, subscriber_qos
from jaw_tasks.ros.stream_parameters import declare_stream_targeting
from jaw_tasks.wire import messages as m
from jaw_tasks.wire.diagnostics import controller_diagnostics_cdr

Pose = tuple[np.ndarray, np.ndarray]
#: Wall time between takes of the targets while a state waits for them, s.
TARGET_RETRY_S = 1e-4


class InverseControllerNode(Node):
    """Computes activations for each published state (see the module doc)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('inverse_controller', **kwargs)
        d = self.declare_parameter
        self.h_s = d('h_s', 1e-3, descriptor('time step of the simulation it drives, s', float_range=(1e-6, 0.01))).value
        self.lock_step = d('lock_step', True, descriptor('wait for complete targets (true) or track the latest')).value
        self.model = build_model(declare_config(self, 'model', ModelConfig))
        config = declare_config(self, 'controller', ControllerConfig, read_only=False)
        self.controller = TrackingController(self.model, self.h_s, config)
        self.controller.warm_up()  # compile before the graph starts: the first answer is then on time
        #: ``target_stream``: targets interpolated from a sampled stream (motion capture) at its own rate.
        self.stream = declare_stream_targeting(self, self.model, self.h_s, self.lock_step)
        #: Lock-step: wait for a force target each step (the model has a bite plane to apply it to).
        self.awaits_force_targets = any(name in BITE_PLANES for name in self.model.constraint_names)
        self.error: str | None = None
        self.held_steps = self.failed_steps = 0
        self.published: dict[str, int] = {}
        self._poses: dict[int, Pose] = {}
        self._forces: dict[int, dict[str, float]] = {}
        self._force_names: tuple[str, ...] = ()  # those of the last force target (the decoder's fast path)
        self._state: tuple[int, JawState] | None = None
        qos = subscriber_qos(self.lock_step)
        self.create_subscription(Odometry, m.STATE, self.on_state, qos, raw=True)
        self._targets = PolledReaders(self)
        self._targets.subscribe(m.TARGET_POSE, PoseStamped, qos)
        self._targets.subscribe(m.TARGET_FORCES, JointState, qos)
        self._retry = self.create_timer(TARGET_RETRY_S, self._answer, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._retry.cancel()  # runs only while a state waits for its targets
        self._pubs = {m.ACTIVATIONS: self.create_publisher(JointState, m.ACTIVATIONS, PUBLISHER_QOS),
                      m.DIAGNOSTICS: self.create_publisher(DiagnosticArray, m.DIAGNOSTICS, PUBLISHER_QOS)}
        self.add_on_set_parameters_callback(self._on_set)

    @property
    def done(self) -> bool:
        """True after an error (the controller otherwise runs until stopped)."""
        return self.error is not None

    def _on_set(self, params: list[Any]) -> SetParametersResult:
        """Validate changed ``controller.*`` values with the library and rebuild the QP."""
        changed = {p.name: p.value for p in params if p.name.startswith('controller.')}
        if not changed:
            return SetParametersResult(successful=True)
        try:
            config = config_from_parameters(self, 'controller', ControllerConfig, changed)
            controller = TrackingController(self.model, self.h_s, config)
        except (ConfigError, InverseError) as err:
            return SetParametersResult(successful=False, reason=str(err))
        controller.reset(self.controller.previous_activations)
        self.controller = controller
        return SetParametersResult(successful=True)

    def on_state(self, data: bytes) -> None:
        """Keep the state; answer it when the targets are there."""
        self._state = m.state_from_cdr(data, self.model.com_body_m)
        self._answer()

    def _take_targets(self) -> None:
        """Take the targets that arrived: poses and force targets by stamp (real time: the latest)."""
        for _, data in self._targets.take(m.TARGET_POSE):
            t_ns, R, p = m.pose_from_cdr(data)
            if self.stream is not None:
                self.stream.stream.add(t_ns * 1e-9, R, p)
                continue
            self._poses[t_ns] = R, p
            if not self.lock_step and len(self._poses) > 2:
                del self._poses[min(self._poses)]
        for _, data in self._targets.take(m.TARGET_FORCES):
            self._keep_forces(data)

    def _keep_forces(self, data: bytes) -> None:
        """Keep a force target by stamp (real time: the latest); lock-step without a bite plane: error."""
        if not self.lock_step:
            self._forces.clear()
        t_ns, forces = m.forces_from_cdr(data, self._force_names)
        if self.lock_step and not self.awaits_force_targets and self.error is None:
            self.error = (f'force target for {sorted(forces)} at t = {t_ns * 1e-9:.6f} s, but the model has no bite '
                          f'plane (model.bite_planes) to apply it to; the lock-step controller does not use it')
            self.get_logger().error(self.error)
            return
        self._force_names = tuple(forces)
        self._forces[t_ns] = forces

    def _target(self, t_ns: int) -> StepTarget | None:
        """The step target for the state at ``t_ns``, or None while incomplete."""
        if self.stream is not None:
            return self.stream.target(t_ns * 1e-9)
        if not self.lock_step:
            if not self._poses:
                return None
            samples = sorted(self._poses.items())
            (t0, (R0, p0)), (t1, (R1, p1)) = samples[0], samples[-1]
            frame = frame_target_between(R0, p0, R1, p1, (t1 - t0) * 1e-9 if t1 > t0 else 1.0)
            forces = next(iter(self._forces.values()), {})
            return StepTarget(frame=frame._replace(R=R1, p_m=p1), constraint_forces_N=forces)
        later = [t for t in self._poses if t > t_ns]
        if t_ns not in self._poses or not later:
            return None
        t_next = min(later)
        if self.awaits_force_targets and t_next not in self._forces:
            return None
        (R0, p0), (R1, p1) = self._poses[t_ns], self._poses[t_next]
        target = StepTarget(frame=frame_target_between(R0, p0, R1, p1, self.h_s),
                            constraint_forces_N=self._forces.get(t_next, {}))
        for store in (self._poses, self._forces):
            for t in [t for t in store if t < t_next]:
                del store[t]
        return target

    def _answer(self) -> None:
        """Compute and publish the activations of the current state if its targets are complete.

        Takes the targets first; while they are incomplete the retry timer calls this again.
        """
        if self._state is None or self.done:
            self._retry.cancel()
            return
        self._take_targets()
        if self.done:  # a refused force target
            self._retry.cancel()
            return
        t_ns, state = self._state
        target = self._target(t_ns)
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
            control = self.controller.compute(state, target)
        except (InverseError, PlausibilityError) as err:
            self.failed_steps += 1
            self.error = f't = {state.t_s:.6f} s: {err}'
            self.get_logger().error(self.error)
            self._publish(m.DIAGNOSTICS, controller_diagnostics_cdr(
                None, t_ns, held_steps=self.held_steps, failed_steps=self.failed_steps,
                constraint_names=names, error=str(err)))
            return
        self.held_steps += control.held
        self._publish(m.ACTIVATIONS, m.activations_cdr(self.model.activation_names, control.activations, t_ns))
        warn, extra = self.stream.diagnostics() if self.stream is not None else (False, None)
        self._publish(m.DIAGNOSTICS, controller_diagnostics_cdr(
            control, t_ns, held_steps=self.held_steps, failed_steps=self.failed_steps, constraint_names=names,
            extra=extra, warn=warn))

    def _publish(self, topic: str, msg: object) -> None:
        self._pubs[topic].publish(msg)
        self.published[topic] = self.published.get(topic, 0) + 1

    def finish(self) -> None:
        """Wait until subscribers have acknowledged every published message."""
        wait_for_acks(list(self._pubs.values()))

    def destroy_node(self) -> None:
        """Destroy the polled target subscriptions too."""
        self._targets.destroy()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """``ros2 run jaw_lab inverse_controller [--ros-args --params-file config/inverse_controller.yaml]``."""
    return run_node(InverseControllerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
