"""Excitation-activation dynamics against the analytic first-order responses; its exact inverse and box."""
from __future__ import annotations

import numpy as np
import pytest

from jaw_inverse.activation import ActivationDynamics
from jaw_inverse.errors import ControllerConfigError

TAU_ACT_S, TAU_DEACT_S = 0.015, 0.050


def rise_time_s(a: np.ndarray) -> np.ndarray:
    """Time to rise from 0 to ``a`` with u = 1: the integral of tau_act (0.5 + 1.5 a) / (1 - a) da."""
    return TAU_ACT_S * (-2.0 * np.log1p(-a) - 1.5 * a)


def fall_from_one(t_s: np.ndarray) -> np.ndarray:
    """Activation at ``t_s`` falling from 1 with u = 0: a / (0.5 + 1.5 a) = 0.5 exp(-t / (2 tau_deact))."""
    r = 0.5 * np.exp(-t_s / (2.0 * TAU_DEACT_S))
    return 0.5 * r / (1.0 - 1.5 * r)


def step_response(dynamics: ActivationDynamics, u: float, a0: float, h_s: float, n: int) -> np.ndarray:
    return dynamics.integrate(np.full((n, 1), u), np.array([a0]), h_s)[:, 0]


@pytest.mark.parametrize('h_s', [1e-3, 1e-4])
def test_rise_follows_the_analytic_response_at_first_order_in_h(h_s):
    dynamics = ActivationDynamics(TAU_ACT_S, TAU_DEACT_S)
    a = step_response(dynamics, 1.0, 0.0, h_s, round(0.1 / h_s))
    t_end = h_s * np.arange(1, a.size + 1)  # the step's activation holds at its end (backward Euler)
    error_s = np.abs(rise_time_s(a[a < 0.99]) - t_end[a < 0.99])
    assert error_s.max() < 3.0 * h_s  # a time shift of the order of one step, shrinking with h
    half_s = float(rise_time_s(np.array(0.5)))  # 9.54 ms
    assert a[round(half_s / h_s) - 1] == pytest.approx(0.5, abs=30.0 * h_s)


@pytest.mark.parametrize('h_s', [1e-3, 1e-4])
def test_fall_follows_the_analytic_response(h_s):
    dynamics = ActivationDynamics(TAU_ACT_S, TAU_DEACT_S)
    a = step_response(dynamics, 0.0, 1.0, h_s, round(0.2 / h_s))
    exact = fall_from_one(h_s * np.arange(1, a.size + 1))
    assert np.abs(a - exact).max() < 5.0 * h_s / TAU_DEACT_S * 0.1
    assert np.all(np.diff(a) < 0.0)


def test_the_error_is_first_order_in_the_step():
    dynamics = ActivationDynamics(TAU_ACT_S, TAU_DEACT_S)
    errors = []
    for h_s in (2e-3, 1e-3, 5e-4):
        a = step_response(dynamics, 0.0, 1.0, h_s, round(0.1 / h_s))
        errors.append(np.abs(a - fall_from_one(h_s * np.arange(1, a.size + 1))).max())
    assert errors[0] / errors[1] == pytest.approx(2.0, rel=0.15)
    assert errors[1] / errors[2] == pytest.approx(2.0, rel=0.15)


def test_excitation_inverts_the_step_exactly_on_both_branches():
    dynamics = ActivationDynamics(0.01, 0.04)
    rng = np.random.default_rng(3)
    a, u = rng.uniform(0, 1, 500), rng.uniform(0, 1, 500)
    a_next = dynamics.next_activation(a, u, 1e-3)
    assert np.abs(dynamics.excitation(a, a_next, 1e-3) - u).max() < 1e-11
    assert np.all((a_next - a) * (u - a) >= 0.0)  # moves towards the excitation
    assert dynamics.excitation(0.3, 0.3, 1e-3) == pytest.approx(0.3)  # the kink: u = a holds a


def test_reachable_box_is_the_image_of_the_excitation_box():
    dynamics = ActivationDynamics()
    a = np.array([0.0, 0.2, 0.9, 1.0])
    lo, hi = dynamics.reachable(a, np.zeros(4), np.ones(4), 1e-3)
    assert np.all(lo <= a) and np.all(a <= hi)
    assert hi[0] == pytest.approx(1e-3 / (0.5 * 0.015 + 1e-3))  # from rest, u = 1: h / (tau_act / 2 + h)
    u = np.linspace(0, 1, 101)
    images = dynamics.next_activation(np.full(101, 0.2), u, 1e-3)
    assert np.all(np.diff(images) > 0) and images[0] == lo[1] and images[-1] == hi[1]


@pytest.mark.parametrize('field, value', [('activation_time_constant_s', 0.0), ('deactivation_time_constant_s', 2.0)])
def test_time_constants_out_of_range_are_refused_by_name(field, value):
    with pytest.raises(ControllerConfigError, match=field):
        ActivationDynamics(**{field: value})
