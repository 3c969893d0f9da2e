"""jaw_sim.backward_euler: ArtiSynth's BackwardEuler step against an independent projection and jaw_lab's step."""
from __future__ import annotations

import dataclasses

import numpy as np
from scipy.linalg import null_space

from jaw_sim.backward_euler import BackwardEulerSimulator
from jaw_sim.model import ModelConfig, build_model
from jaw_sim.simulator import Simulator
from tests.support.sim_cases import posture_state

ACTIVATION = 0.05


def _opening(stepper: type[Simulator], h_s: float, duration_s: float, constrained: bool = True) -> Simulator:
    model = build_model(ModelConfig())
    if not constrained:
        model = dataclasses.replace(model, constraints=())
    sim = stepper(model, h_s)
    sim.reset(posture_state('OPEN', model))
    a = np.full(model.n_activations, ACTIVATION)
    for _ in range(round(duration_s / h_s)):
        sim.step(a)
    return sim


def test_without_constraints_it_is_jaw_labs_step():
    ours = _opening(Simulator, 1e-3, 0.05, constrained=False).state
    theirs = _opening(BackwardEulerSimulator, 1e-3, 0.05, constrained=False).state
    assert np.abs(ours.com_m - theirs.com_m).max() < 1e-14
    assert np.abs(ours.twist - theirs.twist).max() < 1e-12


def test_step_is_the_mass_projection_of_the_unconstrained_implicit_step():
    """Velocity after one step = argmin (u - u*)^T M (u - u*) over G u = g, solved on G's null space."""
    sim = _opening(BackwardEulerSimulator, 1e-3, 0.02)
    ev, h = sim.evaluate(), sim.h_s
    a = np.full(sim.model.n_activations, ACTIVATION)
    u_free = np.linalg.solve(ev.M_hat, ev.rhs_free + h * ev.A @ a)
    mass = ev.M_hat + h * ev.D + h * h * ev.K
    assert np.abs(mass - mass.T).max() < 1e-12 * np.abs(mass).max()  # a mass matrix: no stiffness left in it
    basis = null_space(ev.G)
    particular = np.linalg.lstsq(ev.G, ev.g, rcond=None)[0]
    z = np.linalg.solve(basis.T @ mass @ basis, basis.T @ mass @ (u_free - particular))
    expected = particular + basis @ z
    record = sim.step(a)
    assert np.abs(sim.state.twist - expected).max() < 1e-9 * np.abs(expected).max()
    impulse = mass @ (sim.state.twist - u_free)  # what the constraints did, G^T lam
    assert np.abs(ev.G.T @ (h * record.constraint_force_N) - impulse).max() < 1e-9 * np.abs(impulse).max()


def test_difference_from_jaw_labs_step_is_first_order_in_h():
    """The projection's unaccounted force (h D + h^2 K)(u* - u+) / h vanishes with h: the gap halves with h."""
    gaps = []
    for h_s in (1e-3, 5e-4):
        ours = _opening(Simulator, h_s, 0.1).state
        theirs = _opening(BackwardEulerSimulator, h_s, 0.1).state
        gaps.append(np.linalg.norm(ours.com_m - theirs.com_m))
    assert gaps[0] > 1e-3  # measured 5.6 mm of the centre of mass after 0.1 s: a real difference ...
    assert 1.7 < gaps[0] / gaps[1] < 2.3  # ... of first order (measured 1.96; 1.86 from 0.5 to 0.25 ms)
