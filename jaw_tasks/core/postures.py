"""Jaw postures: the data package's IP, OPEN, CLOSE, DEV15, DEV10, and REST from the dynamics.

REST is by default not read from the data: it is the zero-activation static equilibrium of the
model in use, found by letting the model settle (semi-implicit dynamics, damping only) until its
speed is below ``1e-9`` (m/s and rad/s combined); tests compare it with the data's value. A patient
with ``ModelConfig(rest_posture='data')`` (a calibrated one) takes REST as measured: the data's
pose, whatever the model's passive equilibrium is.
"""
from __future__ import annotations

import dataclasses
from functools import lru_cache
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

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
    sim = Simulator(model, h_s)
    zero = np.zeros(model.n_activations)
    for _ in range(int(max_time_s / h_s)):
        sim.step(zero)
        if np.linalg.norm(sim.state.twist) < 1e-9:
            state = sim.state
            return Posture('REST', state.R.copy(), state.body_origin_m(model.com_body_m))
    speed = np.linalg.norm(sim.state.twist)
    raise TaskError(f'REST: the model did not settle within {max_time_s} s (speed {speed:.3g})')
