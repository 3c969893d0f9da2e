"""jaw_inverse.targets: frame targets measured at a stated point, rotation weight, bad targets refused."""
from __future__ import annotations

import numpy as np
import pytest

from jaw_inverse.controller import TrackingController
from jaw_inverse.errors import TargetError
from jaw_inverse.targets import FrameTarget, StepTarget
from jaw_sim.model import ModelConfig, build_model
from jaw_sim.rotations import (
    exp_so3,
    log_so3,
    skew,
)
from jaw_sim.simulator import Simulator
from jaw_tasks.core.postures import posture


def test_bad_targets_are_refused_with_the_field_named():
    model = build_model(ModelConfig(bite_planes=('RBITE',)))
    controller = TrackingController(model, 1e-3)
    state = posture('DEV15').state(model)
    ok = FrameTarget(state.R, state.body_origin_m(model.com_body_m), np.zeros(3), np.zeros(3))
    cases = [
        (ok._replace(p_m=np.array([np.nan, 0, 0])), r'frame.p_m: must be finite'),
        (ok._replace(omega_rad_s=np.array([0, np.inf, 0])), r'frame.omega_rad_s: must be finite'),
        (ok._replace(R=2 * np.eye(3)), r'frame.R: not a rotation matrix'),
        (ok._replace(R=np.eye(3), p_m=np.array([0.0, 0.0, -0.08])),
         r'frame: target moves the incisor 80.0 mm .* at most 50.0 mm'),
        (ok._replace(v_m_s=np.zeros(2)), r'frame.v_m_s: expected shape \(3,\)'),
    ]
    for frame, message in cases:
        with pytest.raises(TargetError, match=message):
            controller.compute(state, StepTarget(frame=frame))
    with pytest.raises(TargetError, match=r"unknown constraint 'LBITE'; the model has \['RTMJ', 'RPOST', 'RBITE'\]"):
        controller.compute(state, StepTarget(frame=ok, constraint_forces_N={'LBITE': 10.0}))
    with pytest.raises(TargetError, match=r'constraint_forces_N\[RBITE\]: nan N is out of range'):
        controller.compute(state, StepTarget(frame=ok, constraint_forces_N={'RBITE': float('nan')}))
    with pytest.raises(TargetError, match=r'target: empty'):
        controller.compute(state, StepTarget())


def test_frame_rows_at_a_point_match_rows_assembled_by_hand():
    """P and q of the QP equal ``S J Hu`` built here from the point's kinematics (paper preset, T = h)."""
    model = build_model()
    h = 1e-3
    start = posture('REST').state(model).as_received(model.com_body_m)
    condyle = model.body_points_m[model.point_index('right_condyle')]
    R_t = exp_so3(np.array([0.05, -0.02, 0.01])) @ start.R
    frame = FrameTarget(R_t, start.body_origin_m(model.com_body_m) + [1e-3, -2e-3, 0.5e-3],
                        np.array([0.01, 0.0, -0.02]), np.array([0.3, 0.1, -0.2]))
    weight_m = 0.08
    controller = TrackingController(model, h)
    result = controller.compute(start, StepTarget(frame=frame, frame_point_m=condyle, rotation_weight_m=weight_m))
    sim = Simulator(model, h)
    sim.reset(start)
    lin = sim.linearize()
    where = start.R @ (condyle - model.com_body_m) + start.com_m
    J = np.block([[np.eye(3), -skew(where - start.com_m)], [np.zeros((3, 3)), np.eye(3)]])
    target_point = R_t @ condyle + frame.p_m
    v_point = frame.v_m_s + np.cross(frame.omega_rad_s, R_t @ condyle)
    v_star = np.r_[v_point + (target_point - where) / h, frame.omega_rad_s + log_so3(R_t @ start.R.T) / h]
    S = np.diag([1e3] * 3 + [1e3 * weight_m] * 3)
    H, b = S @ J @ lin.Hu, S @ (v_star - J @ lin.u0)
    P = 0.1 * np.diag(1.0 / model.activation_csa_mm2) + H.T @ H
    np.testing.assert_allclose(result.problem.P, P, rtol=1e-10, atol=1e-12 * np.abs(P).max())
    np.testing.assert_allclose(result.problem.q, -H.T @ b, rtol=1e-10, atol=1e-12 * np.abs(H.T @ b).max())
    assert result.position_error_m == pytest.approx(np.linalg.norm(target_point - where), rel=1e-12)


def test_bad_point_or_weight_refused():
    model = build_model()
    state = posture('REST').state(model).as_received(model.com_body_m)
    frame = FrameTarget(state.R, state.body_origin_m(model.com_body_m), np.zeros(3), np.zeros(3))
    controller = TrackingController(model, 1e-3)
    with pytest.raises(TargetError, match='rotation_weight_m'):
        controller.compute(state, StepTarget(frame=frame, rotation_weight_m=-1.0))
    with pytest.raises(TargetError, match='frame_point_m'):
        controller.compute(state, StepTarget(frame=frame, frame_point_m=np.array([np.nan, 0, 0])))
