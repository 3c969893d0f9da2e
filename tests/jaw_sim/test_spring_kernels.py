"""The line and scar force kernels: forces against their energy, Jacobians against finite differences."""
from __future__ import annotations

import numpy as np
import pytest

from jaw_sim.spring_kernels import SCAR_AXIAL, SCAR_ZERO_REST_LENGTH, scar_force_to

ANCHOR = np.array([0.02, -0.03, 0.019])
K_N_PER_M, C_NS_PER_M = 200.0, 3.0


def scar_row(rest_m: float, model: float = SCAR_AXIAL, damping: float = C_NS_PER_M) -> np.ndarray:
    return np.array([*ANCHOR, K_N_PER_M, damping, rest_m, model])


def force(row: np.ndarray, point: np.ndarray, vel: np.ndarray) -> tuple[np.ndarray, ...]:
    f, xp, xv, e = np.zeros(3), np.zeros((3, 3)), np.zeros((3, 3)), np.zeros(3)
    scar_force_to(row, point, vel, f, xp, xv, e)
    return f, xp, xv


def central_difference(fun, x0: np.ndarray, step: float) -> np.ndarray:  # type: ignore[no-untyped-def]
    cols = []
    for i in range(3):
        dx = np.zeros(3)
        dx[i] = step
        cols.append((fun(x0 + dx) - fun(x0 - dx)) / (2 * step))
    return np.array(cols).T


DIRECTION = np.array([1.0, 1.0, -1.0]) / np.sqrt(3.0)
OFF_LINE = np.array([0.3, -0.8, 0.2])


def point_at(length_m: float) -> np.ndarray:
    """A jaw point ``length_m`` from the anchor, off the data's scar direction (all Jacobian terms non-zero)."""
    u = DIRECTION + 0.4 * OFF_LINE
    return ANCHOR - length_m * u / np.linalg.norm(u)


# (rest length, distance): typical; stretched and compressed close to the rest length; near the anchor
POSES = [(0.02, 0.03), (0.02, 0.02 + 1e-5), (0.02, 0.02 - 1e-5), (0.0, 1e-4), (5e-5, 1e-4), (0.06, 0.035)]


@pytest.mark.parametrize('rest_m, length_m', POSES)
def test_axial_jacobians_match_central_differences(rest_m: float, length_m: float) -> None:
    row, point = scar_row(rest_m), point_at(length_m)
    vel = np.array([0.03, -0.02, 0.05])
    _, xp, xv = force(row, point, vel)
    step = 1e-4 * length_m
    xp_fd = central_difference(lambda p: force(row, p, vel)[0], point, step)
    xv_fd = central_difference(lambda v: force(row, point, v)[0], vel, 1e-4)
    assert np.abs(xp - xp_fd).max() <= 1e-6 * np.abs(xp).max()
    assert np.abs(xv - xv_fd).max() <= 1e-8 * np.abs(xv).max()
    # the damping's position term is exercised: it is not the elastic stiffness alone
    e = (ANCHOR - point) / length_m
    elastic = -K_N_PER_M * ((1 - rest_m / length_m) * (np.eye(3) - np.outer(e, e)) + np.outer(e, e))
    assert np.abs(xp - elastic).max() > 1e-3 * np.abs(elastic).max()
    assert np.allclose(xv, -C_NS_PER_M * np.outer(e, e), rtol=0, atol=1e-12)


@pytest.mark.parametrize('rest_m, length_m', POSES)
def test_axial_elastic_force_is_minus_the_gradient_of_its_energy(rest_m: float, length_m: float) -> None:
    row, point = scar_row(rest_m, damping=0.0), point_at(length_m)
    energy = lambda p: 0.5 * K_N_PER_M * (np.linalg.norm(ANCHOR - p) - rest_m) ** 2  # noqa: E731
    step = 1e-4 * min(length_m, abs(length_m - rest_m) or length_m)  # truncation error ~ K step^2 / l
    gradient = np.array([(energy(point + step * d) - energy(point - step * d)) / (2 * step) for d in np.eye(3)])
    f, xp, _ = force(row, point, np.zeros(3))
    assert np.allclose(f, -gradient, rtol=1e-7, atol=1e-9 * K_N_PER_M * length_m)
    assert np.allclose(xp, xp.T, atol=1e-9 * np.abs(xp).max())  # conservative: a symmetric stiffness
    assert np.linalg.norm(f) == pytest.approx(K_N_PER_M * abs(length_m - rest_m), rel=1e-12)


def test_zero_rest_length_axial_spring_is_the_zero_rest_length_spring_but_for_the_damping_across_the_line() -> None:
    point, vel = point_at(0.012), np.array([0.03, -0.02, 0.05])
    iso = force(scar_row(0.0, SCAR_ZERO_REST_LENGTH), point, vel)
    axial = force(scar_row(0.0), point, vel)
    undamped = (force(scar_row(0.0, SCAR_ZERO_REST_LENGTH, 0.0), point, vel),
                force(scar_row(0.0, damping=0.0), point, vel))
    assert np.array_equal(undamped[0][0], undamped[1][0])  # elastic force: bit for bit
    assert np.allclose(undamped[1][1], -K_N_PER_M * np.eye(3), rtol=0, atol=1e-12 * K_N_PER_M)
    e = (ANCHOR - point) / 0.012
    across = (np.eye(3) - np.outer(e, e)) @ vel
    assert np.allclose(axial[0] - iso[0], C_NS_PER_M * across, rtol=0, atol=1e-14)
    assert np.allclose(axial[2] - iso[2], C_NS_PER_M * (np.eye(3) - np.outer(e, e)), rtol=0, atol=1e-14)
    # velocity along the line: the same damping force
    along = force(scar_row(0.0), point, 0.04 * e)[0], force(scar_row(0.0, SCAR_ZERO_REST_LENGTH), point, 0.04 * e)[0]
    assert np.allclose(along[0], along[1], rtol=1e-12, atol=0)


@pytest.mark.parametrize('length_m', [0.0, 1e-18, 0.9e-9])
def test_axial_spring_on_its_anchor_is_not_finite(length_m: float) -> None:
    """Within a nanometre of its anchor the line has no direction: the force is NaN (a step then fails,
    reported), never a direction made of rounding errors."""
    f, xp, _ = force(scar_row(0.01), point_at(length_m), np.zeros(3))
    assert not np.isfinite(f).any() and not np.isfinite(xp).any()
    assert np.isfinite(force(scar_row(0.01), point_at(1.1e-9), np.zeros(3))[0]).all()
