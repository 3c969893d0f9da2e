"""jaw_sim.evaluation: force Jacobians and constraint rows against finite differences."""
from __future__ import annotations

import numpy as np
import pytest

from jaw_sim.model import ModelConfig, build_model
from jaw_sim.rotations import exp_so3
from jaw_sim.simulator import Simulator
from jaw_sim.state import JawState
from tests.support.sim_cases import posture_state


def perturbed(state: JawState, dx: np.ndarray) -> JawState:
    """State moved by the pose perturbation dx = (dc, dtheta): c + dc, exp([dtheta]x) R."""
    return state._replace(com_m=state.com_m + dx[:3], R=exp_so3(dx[3:]) @ state.R)


def central_difference(fun, x0: np.ndarray, step: float) -> np.ndarray:
    cols = []
    for i in range(len(x0)):
        dx = np.zeros_like(x0)
        dx[i] = step
        cols.append((fun(dx) - fun(-dx)) / (2 * step))
    return np.array(cols).T


@pytest.mark.parametrize('model_config', [ModelConfig(), ModelConfig(scar='repository'),
                                          ModelConfig(variant='intact', bite_planes=('RBITE',))])
def test_force_jacobians_match_finite_differences(model_config):
    model = build_model(model_config)
    sim = Simulator(model)
    state = posture_state('OPEN', model, twist=[0.02, -0.03, 0.01, 0.8, -0.5, 0.3])
    ev = sim.evaluator.evaluate(state, sim.h_s)
    wrench = lambda s: sim.evaluator.evaluate(s, sim.h_s).passive_wrench  # noqa: E731
    K_fd = central_difference(lambda dx: wrench(perturbed(state, dx)), np.zeros(6), 1e-7)
    D_fd = central_difference(lambda du: wrench(state.with_twist(state.twist + du)), np.zeros(6), 1e-6)
    assert np.abs(ev.K - K_fd).max() < 1e-6 * np.abs(ev.K).max()
    assert np.abs(ev.D - D_fd).max() < 1e-6 * np.abs(ev.D).max()
    # The stiffness really is exercised: stretched muscles and the scar make it non-trivial.
    assert np.abs(ev.K).max() > 1.0


def test_constraint_rows_are_the_position_jacobians_of_the_violation():
    sim = Simulator(build_model(ModelConfig(bite_planes=('RBITE',))))
    state = posture_state('DEV15')
    violation = lambda dx: sim.evaluator.evaluate(perturbed(state, dx), sim.h_s).violation_m  # noqa: E731
    G_fd = central_difference(violation, np.zeros(6), 1e-7)
    G = sim.evaluator.evaluate(state, sim.h_s).G
    assert np.abs(G - G_fd).max() < 1e-6 * np.abs(G).max()
