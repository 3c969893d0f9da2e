"""Jaw postures: the data package's IP, OPEN, CLOSE, DEV15, DEV10, and REST from the dynamics.

REST is by default not read from the data: it is the zero-activation static equilibrium of the
model in use, found by letting the model settle (semi-implicit dynamics, damping only) until its
speed is below ``1e-9`` (m/s and rad/s combined); tests compare it with the data's value. The
settling runs in one compiled call (:meth:`jaw_sim.fused.FusedSimulator.settle`), first at the
largest step (:data:`SETTLE_H_S`: the same equilibrium, ~10x fewer steps), then at the run's step
until it is at rest there too (usually one step). Measured (``bench/bench_step.py``): the paper's
model settles in ~700 steps and ~10 ms against 6,688 reference steps and ~0.5 s; the equilibrium
agrees with the reference's settling at 1 ms to ~1e-11 rad and m (``tests/jaw_tasks/core/test_postures.py``);
each is 1e-9 speed away from the exact one. Models with compliant contact settle by reference steps.
:func:`rest_posture` is cached per :class:`~jaw_sim.model.ModelConfig` (its fields are the key). A patient
with ``ModelConfig(rest_posture='data')`` (a calibrated one) takes REST as measured: the data's
pose, whatever the model's passive equilibrium is.
"""
from __future__ import annotations

import dataclasses
from functools import lru_cache
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from jaw_sim.fused import FusedSimulator
from jaw_sim.model import JawModel, ModelConfig, build_model, posture_data
from jaw_sim.simulator import Simulator
from jaw_sim.state import JawState
from jaw_tasks.core.errors import TaskError

Array = NDArray[np.float64]

DATA_POSTURES = ('IP', 'OPEN', 'CLOSE', 'DEV15', 'DEV10')
POSTURES = DATA_POSTURES + ('REST',)
#: The data package's REST used by ``ModelConfig(rest_posture='data')``: the equilibrium of the
#: paper's model with the recommended scar (``postures.json`` REST ``rest_solutions``).
DATA_REST_SOLUTION = 'paper_single_spring_recommended'
#: Speed below which the settling model is at rest, m/s and rad/s combined (``|twist|``).
REST_SPEED_TOL = 1e-9
#: Step of the first settling stage, s (the largest the simulator allows).
SETTLE_H_S = 0.01


class Posture(NamedTuple):
    """A named pose of the jaw body frame: ``x_world = R x_body + p_m`` (m)."""

    name: str
    R: Array
    p_m: Array

    def state(self, model: JawModel, t_s: float = 0.0) -> JawState:
        """The model at rest in this posture (as carried exactly by a pose message)."""
        return JawState.from_pose(self.R, self.p_m, model.com_body_m, t_s).message_exact(model.com_body_m)

    def point_m(self, body_point_m: Array) -> Array:
        """World position of a body point in this posture, m."""
        return self.R @ body_point_m + self.p_m


def posture(name: str, model_config: ModelConfig | None = None) -> Posture:
    """The posture ``name`` (one of :data:`POSTURES`); REST depends on the model.

    Raises
    ------
    TaskError
        Unknown posture name (the message lists the known ones).
    """
    if name == 'REST':
        config = model_config or ModelConfig()
        if config.rest_posture == 'data':
            data = posture_data()['REST']['rest_solutions'][DATA_REST_SOLUTION]
            return Posture('REST', np.array(data['R'], dtype=float), np.array(data['p_m'], dtype=float))
        return rest_posture(config)
    if name not in DATA_POSTURES:
        raise TaskError(f'posture: unknown {name!r}; known postures are {list(POSTURES)}')
    data = posture_data()[name]
    return Posture(name, np.array(data['R'], dtype=float), np.array(data['p_m'], dtype=float))


@lru_cache(maxsize=8)
def rest_posture(model_config: ModelConfig, h_s: float = 1e-3, max_time_s: float = 30.0) -> Posture:
    """Zero-activation static equilibrium of the model, reached by settling from IP.

    Raises
    ------
    TaskError
        The model did not come to rest within ``max_time_s``.
    """
    model = build_model(dataclasses.replace(model_config, bite_planes=()))
    if model_config.contact_compliance_per_kg > 0.0:
        return _rest_by_steps(model, h_s, max_time_s)
    coarse = FusedSimulator(model, SETTLE_H_S)
    coarse.settle(REST_SPEED_TOL, int(max_time_s / SETTLE_H_S))
    s = coarse.state
    sim = FusedSimulator(model, h_s, JawState(s.R, s.com_m, s.v_m_s, s.omega_rad_s, 0.0))
    if sim.settle(REST_SPEED_TOL, int(max_time_s / h_s)):
        state = sim.state
        return Posture('REST', state.R.copy(), state.body_origin_m(model.com_body_m))
    speed = np.linalg.norm(sim.state.twist)
    raise TaskError(f'REST: the model did not settle within {max_time_s} s (speed {speed:.3g})')


def _rest_by_steps(model: JawModel, h_s: float, max_time_s: float) -> Posture:
    """:func:`rest_posture` by reference steps (compliant contact, which the compiled settling has not)."""
    sim = Simulator(model, h_s)
    zero = np.zeros(model.n_activations)
    for _ in range(int(max_time_s / h_s)):
        sim.step(zero)
        if np.linalg.norm(sim.state.twist) < REST_SPEED_TOL:
            state = sim.state
            return Posture('REST', state.R.copy(), state.body_origin_m(model.com_body_m))
    speed = np.linalg.norm(sim.state.twist)
    raise TaskError(f'REST: the model did not settle within {max_time_s} s (speed {speed:.3g})')
