"""jaw_sim.model_config: model options for the ArtiSynth set-ups (constraint sets, walls, muscle parts)."""
from __future__ import annotations

import numpy as np
import pytest

from jaw_sim.errors import ConfigError
from jaw_sim.loads import PointLoad
from jaw_sim.model import ModelConfig, build_model
from jaw_sim.simulator import Simulator
from tests.support.model_options_cases import JAW_DEMO


def test_defaults_build_the_paper_model_unchanged():
    model = build_model(ModelConfig())
    assert model.constraint_names == ('RTMJ', 'RPOST')
    assert not any(c.unilateral for c in model.constraints) and len(model.constraints[0].normals) == 20
    assert (model.frame_damping_Ns_per_m, model.frame_damping_Nms_per_rad) == (20.0, 2e-4)


def test_jaw_demo_constraint_set():
    model = build_model(JAW_DEMO)
    assert model.constraint_names == ('RTMJ', 'RPOST', 'LTMJ', 'LPOST', 'RBITE', 'LBITE', 'RLTRL', 'LLTRL')
    assert [c.unilateral for c in model.constraints] == [False, True, False, True, True, True, True, True]
    tmj = model.constraints[0]
    np.testing.assert_allclose(tmj.normals[0], [0.0, np.sin(np.radians(40)), -np.cos(np.radians(40))], atol=1e-9)
    assert (model.frame_damping_Ns_per_m, model.frame_damping_Nms_per_rad) == (10.0, 1e-4)


def test_lateral_wall_clearance_moves_the_wall_outward():
    sim = Simulator(build_model(ModelConfig(variant='intact', lateral_walls=('RLTRL', 'LLTRL'),
                                            lateral_wall_clearance_m=1e-4)))
    ev = sim.evaluate()
    np.testing.assert_allclose(ev.violation_m[-2:], [1e-4, 1e-4], rtol=1e-9)  # allowed side, 0.1 mm away


@pytest.mark.parametrize('field, value, message', [
    ('tmj_surface', 'flat', 'tmj_surface'),
    ('posterior_wall', 'none', 'posterior_wall'),
    ('lateral_walls', ('LLTRL',), r'lateral_walls\[0\]'),
    ('lateral_wall_clearance_m', -1e-3, 'lateral_wall_clearance_m'),
    ('frame_damping_Ns_per_m', -1.0, 'frame_damping_Ns_per_m'),
    ('contact_compliance_per_kg', 1.0, 'contact_compliance_per_kg'),
])
def test_bad_options_name_the_field(field, value, message):
    with pytest.raises(ConfigError, match=message):
        ModelConfig(**{field: value})  # hemi: the left wall is on the resected condyle


def test_separate_mylohyoid_parts_keep_both_lines():
    both = build_model(ModelConfig(variant='intact'))
    separate = build_model(ModelConfig(variant='intact', rmy='separate_parts'))
    assert separate.line_names == both.line_names  # no line removed (passive forces kept)
    assert separate.n_activations == both.n_activations + 2
    rpm = separate.line_names.index('rpm')
    assert separate.activation_names[int(np.argmax(separate.activation_map[rpm]))] == 'RMYP'
    ram = separate.line_names.index('ram')
    assert separate.activation_names[int(np.argmax(separate.activation_map[ram]))] == 'RMY'
    assert np.count_nonzero(separate.activation_map[:, separate.activation_names.index('RMY')]) == 1


def test_prescribed_line_ends_move_the_muscle_geometry():
    model = build_model(ModelConfig(variant='intact'))
    sim = Simulator(model)
    ref = Simulator(model)
    sim.set_line_fixed_points(model.line_fixed_point_m)  # unchanged ends: identical runs, bit for bit
    a = np.zeros(model.n_activations)
    for _ in range(50):
        r1, r2 = sim.step(a), ref.step(a)
    np.testing.assert_array_equal(r1.incisor_m, r2.incisor_m)
    moved = model.line_fixed_point_m.copy()
    gh = model.line_names.index('rgh')
    moved[gh] += [0.0, -0.004, 0.006]  # hyoid end 4 mm forward, 6 mm up
    sim.set_line_fixed_points(moved)
    ev = sim.evaluate()
    jaw_point = sim.state.point_m(model.line_jaw_point_m[gh], model.com_body_m)
    assert ev.length_m[gh] == pytest.approx(np.linalg.norm(moved[gh] - jaw_point), rel=1e-12)
    assert ev.length_m[gh] != pytest.approx(np.linalg.norm(model.line_fixed_point_m[gh] - jaw_point), rel=1e-6)
    with pytest.raises(ValueError, match='line fixed points'):
        sim.set_line_fixed_points(moved[:3])


def test_absent_posterior_wall_removes_the_walls_and_frees_the_condyle() -> None:
    """``posterior_wall: absent`` (a data README unknown for clenches): no RPOST/LPOST rows; pushed
    backwards at the incisor, the condyle leaves the wall's plane (measured 3.7 mm in 0.2 s), which
    with the (bilateral) wall it cannot."""
    for variant in ('hemi', 'intact'):
        names = build_model(ModelConfig(variant=variant, posterior_wall='absent')).constraint_names
        assert not {'RPOST', 'LPOST'} & set(names), names
    reference = build_model(ModelConfig())
    wall = reference.constraints[reference.constraint_names.index('RPOST')]
    normal = wall.normals[0] / np.linalg.norm(wall.normals[0])  # into the allowed side
    crossing = {}
    for option in ('as_joint', 'absent'):
        model = build_model(ModelConfig(posterior_wall=option))
        sim = Simulator(model, 1e-3)
        incisor = model.body_points_m[model.point_index('lower_incisor')]
        condyle = model.body_points_m[wall.point_index]
        push = PointLoad(incisor, np.array([0.0, 5.0, 0.0]))  # 5 N towards posterior (+y)
        for _ in range(200):
            sim.step(np.zeros(model.n_activations), (push,))
        moved = sim.state.R @ condyle + sim.state.body_origin_m(model.com_body_m) - condyle
        crossing[option] = abs(float(moved @ normal))  # distance from the wall's plane
    assert crossing['as_joint'] < 1e-6, crossing  # the wall holds (drift level)
    assert crossing['absent'] > 1e-3, crossing  # without it the condyle moves more than 1 mm off the plane
