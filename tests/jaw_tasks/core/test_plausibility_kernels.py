"""jaw_tasks.core.plausibility_kernels: the compiled monitor values equal the numpy formulas to 1e-12."""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from jaw_inverse.targets import FrameTarget
from jaw_sim.model import build_model
from jaw_sim.state import JawState
from jaw_tasks.core.plausibility import PlausibilityLimits, PlausibilityMonitor
from jaw_tasks.core.plausibility_kernels import VALUES, monitor_values
from jaw_tasks.core.postures import posture


def _numpy_values(model, ip, target, state):
    """The monitor's quantities written with numpy and scipy, independently of the kernel."""
    incisor_b = model.body_points_m[model.point_index('lower_incisor')]
    condyles_b = model.body_points_m[[model.point_index('right_condyle'), model.point_index('left_condyle')]]
    ip_condyles = condyles_b @ ip.R.T + ip.p_m
    com_b = model.com_body_m

    def joint_space(R, p):
        rotation = Rotation.from_matrix(R @ ip.R.T).magnitude()
        return rotation, np.linalg.norm(condyles_b @ R.T + p - ip_condyles, axis=1).max()

    incisor = state.point_m(incisor_b, com_b)
    lever = target.R @ incisor_b
    return np.array([
        *joint_space(target.R, target.p_m),
        np.linalg.norm(target.v_m_s + np.cross(target.omega_rad_s, lever)), np.linalg.norm(target.omega_rad_s),
        *joint_space(state.R, state.body_origin_m(com_b)),
        np.linalg.norm(state.v_m_s + np.cross(state.omega_rad_s, incisor - state.com_m)),
        np.linalg.norm(state.omega_rad_s),
        np.linalg.norm(lever + target.p_m - incisor)])


def _random_case(rng, ip):
    R_t = Rotation.from_rotvec(rng.normal(scale=0.3, size=3)).as_matrix() @ ip.R
    R_s = Rotation.from_rotvec(rng.normal(scale=0.3, size=3)).as_matrix() @ ip.R
    target = FrameTarget(R_t, ip.p_m + rng.normal(scale=0.01, size=3), rng.normal(size=3), rng.normal(scale=10, size=3))
    state = JawState(R_s, ip.p_m + rng.normal(scale=0.01, size=3), rng.normal(size=3), rng.normal(scale=10, size=3))
    return target, state


def test_values_equal_the_numpy_formulas_on_random_poses_and_speeds():
    model, ip = build_model(), posture('IP')
    incisor_b = model.body_points_m[model.point_index('lower_incisor')]
    condyles_b = model.body_points_m[[model.point_index('right_condyle'), model.point_index('left_condyle')]]
    ip_condyles = condyles_b @ ip.R.T + ip.p_m
    rng = np.random.default_rng(7)
    for _ in range(200):
        target, state = _random_case(rng, ip)
        got = monitor_values(target.R, target.p_m, target.v_m_s, target.omega_rad_s, state.R, state.com_m,
                             state.v_m_s, state.omega_rad_s, model.com_body_m, incisor_b, ip.R, condyles_b,
                             ip_condyles)
        np.testing.assert_allclose(got, _numpy_values(model, ip, target, state), rtol=0, atol=1e-12)


def test_the_monitor_reports_the_first_exceeded_limit_in_the_order_checked():
    """Each limit in turn set just below its value: the monitor names that limit, unless an earlier one also fires."""
    model, ip = build_model(), posture('IP')
    target, state = _random_case(np.random.default_rng(3), ip)
    values = _numpy_values(model, ip, target, state)
    for k, (limit, _) in enumerate(VALUES):
        bounds = {name: 1e9 for name, _ in VALUES}
        bounds[limit] = 0.999 * values[k]
        violation = PlausibilityMonitor(model, ip.R, ip.p_m, PlausibilityLimits(**bounds)).check(state, target)
        # a limit binds both target and state: the first entry of that limit above the bound fires
        first = next(j for j, (name, _) in enumerate(VALUES) if name == limit and values[j] > bounds[limit])
        assert (violation.limit, violation.of) == VALUES[first]
        np.testing.assert_allclose(violation.value, values[first], rtol=0, atol=1e-12)
    assert PlausibilityMonitor(model, ip.R, ip.p_m, PlausibilityLimits(**{n: 1e9 for n, _ in VALUES})).check(
        state, target) is None
