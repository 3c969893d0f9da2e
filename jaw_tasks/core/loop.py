"""Running a task in the library: simulator (the patient) + tracking controller, step by step.

:func:`run_task` is the reference loop; the ROS graph reproduces it message by message.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from jaw_inverse.controller import ControlResult
from jaw_inverse.extended import ExtendedController, make_controller
from jaw_inverse.settings import ControllerConfig
from jaw_inverse.targets import StepTarget
from jaw_sim.config import check_choice, check_range
from jaw_sim.errors import ConfigError
from jaw_sim.fused import FusedSimulator
from jaw_sim.model import JawModel, ModelConfig, build_model
from jaw_sim.simulator import Simulator, StepRecord
from jaw_tasks.core.compiled_loop import run_compiled
from jaw_tasks.core.errors import TaskError
from jaw_tasks.core.tasks import Task
from jaw_tasks.core.timeseries import TimeSeries, TimeSeriesBuilder


@dataclass(frozen=True)
class RunConfig:
    """How to run a task.

    Parameters
    ----------
    h_s : float
        Time step of simulation and control, s.
    model : ModelConfig
        The simulated patient.
    controller : ControllerConfig
        The tracking QP.
    controller_model : ModelConfig, optional
        The controller's own model (defaults to the patient's; differ for mismatch studies).
    kernel : {'compiled', 'fused', 'reference'}
        'compiled' (the default): :func:`run_task` runs every step of the task in one compiled call
        (:mod:`jaw_tasks.core.compiled_loop`; needs ``controller.solver='active_set'``, the default,
        and rigid contact, and refuses anything else by name; the same rows as 'fused' bit for bit;
        :meth:`Run.step` takes the fused step);
        'fused': the simulator step and the controller's QP build are one compiled call each
        (:mod:`jaw_sim.fused`, :mod:`jaw_inverse.fused`; any QP backend, e.g. ``daqp``, and compliant
        contact; same results as 'reference' bit for bit, ~3x faster);
        'reference': the step-by-step implementation they are tested against.
    """

    h_s: float = 1e-3
    model: ModelConfig = field(default_factory=ModelConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    controller_model: ModelConfig | None = None
    kernel: Literal['reference', 'fused', 'compiled'] = 'compiled'

    def __post_init__(self) -> None:
        check_range('h_s', self.h_s, 0.0, 0.01, lo_open=True)
        check_choice('kernel', self.kernel, ('reference', 'fused', 'compiled'))
        if self.kernel == 'compiled':
            if self.controller.solver != 'active_set':
                raise ConfigError(f"kernel: 'compiled' solves the QP in the kernel and needs controller.solver "
                                  f"'active_set'; got {self.controller.solver!r} (use kernel 'fused' for it)")
            if self.controller.extensions:
                raise ConfigError(f"kernel: 'compiled' computes the paper's QP only; controller."
                                  f"{', controller.'.join(self.controller.extensions)} need kernel 'fused' or "
                                  f"'reference'")
            for name, model in (('model', self.model), ('controller_model', self.controller_model)):
                if model is not None and model.contact_compliance_per_kg > 0.0:
                    raise ConfigError(f"kernel: 'compiled' has rigid contact only; {name}.contact_compliance_per_kg "
                                      f"is {model.contact_compliance_per_kg!r} (allowed: 0 with this kernel; "
                                      f"kernel 'fused' has compliant contact)")


class Run:
    """A task set up for running: the patient simulator, the controller and the row builder."""

    def __init__(self, task: Task, config: RunConfig) -> None:
        self.task, self.config = task, config
        self.model: JawModel = build_model(task.model_config(config.model))
        controller_model = build_model(task.model_config(config.controller_model or config.model))
        fused = config.kernel != 'reference'
        self.simulator = (FusedSimulator if fused else Simulator)(self.model, config.h_s, task.start.state(self.model))
        self.controller = make_controller(controller_model, config.h_s, config.controller, fused)
        self.builder = TimeSeriesBuilder(self.model.activation_names, self.model.line_names,
                                         self.model.constraint_names)
        self._incisor_b = self.model.body_points_m[self.model.point_index('lower_incisor')]

    def target(self) -> StepTarget:
        """The task's target for the step from the simulator's current time."""
        return self.task.target(self.simulator.state.t_s, self.config.h_s)

    def record(self, record: StepRecord, control: ControlResult, target: StepTarget, late: bool = False) -> None:
        """Append the row of one step (state, target, activations, forces, QP diagnostics).

        ``late``: the step applied the previous answer (an injected late step, :mod:`jaw_tasks.core.stream_run`).
        """
        frame = target.frame
        if frame is None:
            raise TaskError(f'{self.task.name}: the library loop records frame targets; this task gave none')
        m = self.model
        target_forces = np.array([target.constraint_forces_N.get(n, 0.0) for n in m.constraint_names])
        self.builder.append(
            t_s=record.t_s, R=record.R, p_m=record.p_m, twist=record.twist, incisor_m=record.incisor_m,
            target_R=frame.R, target_p_m=frame.p_m, target_incisor_m=frame.R @ self._incisor_b + frame.p_m,
            activation=record.activations, muscle_length_m=record.muscle_length_m,
            muscle_tension_N=record.muscle_tension_N, muscle_active_N=record.muscle_active_N,
            constraint_force_N=record.constraint_force_N, target_force_N=target_forces,
            scar_force_N=record.scar_force_N, position_error_m=control.position_error_m,
            orientation_error_rad=control.orientation_error_rad, qp_status=control.solution.status,
            qp_iterations=control.solution.iterations, qp_solve_time_s=control.solution.solve_time_s,
            compute_time_s=control.compute_time_s, held=float(control.held), late=float(late),
            **self._excitation_column())

    def _excitation_column(self) -> dict[str, np.ndarray]:
        """``excitation`` beside ``activation`` when the controller has activation dynamics, else nothing."""
        controller = self.controller
        if isinstance(controller, ExtendedController) and controller.dynamics is not None:
            return {'excitation': controller.excitations.copy()}
        return {}

    def step(self) -> tuple[StepRecord, ControlResult]:
        """One controller step and one simulator step.

        The controller sees the state as received from a pose message
        (:meth:`jaw_sim.state.JawState.as_received`), exactly as in the ROS graph.
        """
        target = self.target()
        control = self.controller.compute(self.simulator.state.as_received(self.model.com_body_m), target)
        record = self.simulator.step(control.activations)
        self.record(record, control, target)
        return record, control


def run_task(task: Task, config: RunConfig | None = None,
             progress: Callable[[int, int], None] | None = None) -> TimeSeries:
    """Run ``task`` to its end in the library (no ROS) and return its time series.

    Parameters
    ----------
    task : Task
        What to track.
    config : RunConfig, optional
        Step, models and controller settings.
    progress : callable, optional
        Called as ``progress(step, n_steps)`` after each step (``kernel='compiled'``: after every 50 steps).
    """
    run = Run(task, config or RunConfig())
    if run.config.kernel == 'compiled':
        return run_compiled(run, progress)
    n = task.n_steps(run.config.h_s)
    for i in range(n):
        run.step()
        if progress is not None:
            progress(i + 1, n)
    return run.builder.build()
