"""jaw_sim.model: scar models as parameters, bite-plane offset, bad configuration and model data refused."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from jaw_sim.config import dataclass_from_mapping, load_yaml
from jaw_sim.errors import ConfigError, ModelError
from jaw_sim.evaluation import Evaluator
from jaw_sim.model import ModelConfig, build_model, model_data
from jaw_sim.simulator import Simulator
from jaw_sim.state import JawState
from jaw_tasks.core.loop import RunConfig, run_task
from jaw_tasks.core.tasks import make_task
from tests.support.sim_cases import HEMI

REC = model_data()['scar']['recommended_reimplementation']


def _scar_arrays(config: ModelConfig) -> tuple[np.ndarray, ...]:
    m = build_model(config)
    return m.scar_jaw_point_m, m.scar_anchor_m, m.scar_stiffness_N_per_m, m.scar_damping_Ns_per_m


def test_named_sets_are_the_data_values_bit_for_bit():
    point, anchor, k, d = _scar_arrays(ModelConfig())
    assert np.array_equal(point[0], REC['jaw_point_m']) and np.array_equal(anchor[0], REC['anchor_m'])
    assert k.tolist() == [200.0] and d.tolist() == [1.0]
    point, anchor, k, d = _scar_arrays(ModelConfig(scar='repository'))
    assert np.array_equal(point, anchor) and k.tolist() == [800.0] * 3 and d.tolist() == [0.0] * 3


def test_overrides_equal_to_the_set_give_a_bit_identical_run():
    same = ModelConfig(scar_stiffness_N_per_m=200.0, scar_damping_Ns_per_m=1.0)
    task = make_task('clench_ip', ModelConfig())
    a = run_task(task, RunConfig())
    b = run_task(task, RunConfig(model=same))
    for name in ('activation', 'p_m', 'constraint_force_N', 'scar_force_N'):
        assert np.array_equal(a[name], b[name]), name


def test_pre_stretch_and_point_move_the_anchor_and_set_the_force_at_ip():
    _, anchor, _, _ = _scar_arrays(ModelConfig(scar_pre_stretch_m=0.01))
    assert np.allclose(anchor[0], REC['anchor_m'], atol=1e-12, rtol=0)  # the set's 10 mm, recomputed
    point = (0.04, 0.0, 0.035)
    config = ModelConfig(scar_jaw_point_m=point, scar_pre_stretch_m=0.02, scar_stiffness_N_per_m=300.0)
    model = build_model(config)
    direction = np.asarray(REC['anchor_offset_direction'])
    assert np.allclose(model.scar_anchor_m[0] - point, 0.02 * direction / np.linalg.norm(direction), atol=1e-15)
    ev = Evaluator(model).evaluate(JawState.from_pose(np.eye(3), np.zeros(3), model.com_body_m), 1e-3)
    # zero-rest-length spring at IP: |f| = K * pre-stretch, along the offset direction
    assert np.allclose(ev.scar_force_N, 300.0 * 0.02 * direction / np.linalg.norm(direction), rtol=1e-12)
    zero = build_model(ModelConfig(scar_pre_stretch_m=0.0))
    assert np.array_equal(zero.scar_anchor_m, zero.scar_jaw_point_m)


def test_repository_set_takes_stiffness_and_damping_for_all_three_springs():
    _, _, k, d = _scar_arrays(ModelConfig(scar='repository', scar_stiffness_N_per_m=400.0, scar_damping_Ns_per_m=2.0))
    assert k.tolist() == [400.0] * 3 and d.tolist() == [2.0] * 3


@pytest.mark.parametrize('mapping, message', [
    ({'scar': 'none', 'scar_stiffness_N_per_m': 100.0}, r'scar_stiffness_N_per_m: the model has no scar'),
    ({'scar': 'repository', 'scar_pre_stretch_m': 0.01}, r'scar_pre_stretch_m: only the single spring'),
    ({'scar_stiffness_N_per_m': 5000.0},
     r'model.scar_stiffness_N_per_m: 5000.0 is out of range; allowed \[0.0, 4000.0\]'),
    ({'scar_damping_Ns_per_m': -1.0}, r'scar_damping_Ns_per_m: -1.0 is out of range'),
    ({'scar_pre_stretch_m': 0.05}, r'scar_pre_stretch_m: 0.05 is out of range; allowed \[0.0, 0.03\]'),
    ({'scar_jaw_point_m': [0.0, 0.1]}, r'scar_jaw_point_m: expected 3 coordinates'),
    ({'scar_jaw_point_m': [0.0, 0.5, 0.0]}, r'scar_jaw_point_m\[1\]: 0.5 is out of range'),
    ({'bite_plane_offset_m': 0.1}, r'bite_plane_offset_m: 0.1 is out of range; allowed \[0.0, 0.03\]'),
])
def test_bad_scar_parameters_name_the_field_and_value(mapping, message):
    with pytest.raises(ConfigError, match=message):
        dataclass_from_mapping(ModelConfig, mapping, 'model')


def test_bite_plane_offset_moves_the_plane_along_its_normal():
    base = build_model(ModelConfig(bite_planes=('RBITE',)))
    moved = build_model(dataclasses.replace(base.config, bite_plane_offset_m=0.004))
    a, b = base.constraints[-1], moved.constraints[-1]
    assert np.array_equal(a.normals, b.normals)
    assert np.allclose((b.points_m - a.points_m) @ a.normals[0], 0.004, atol=1e-15)


def test_bad_configuration_is_refused_with_the_field_named(tmp_path):
    with pytest.raises(ConfigError, match=r"variant: 'jaw' is not allowed; choose one of \['hemi', 'intact'\]"):
        ModelConfig(variant='jaw')
    with pytest.raises(ConfigError, match=r"bite_planes\[0\]: 'LBITE' is not allowed; choose one of \['RBITE'\]"):
        ModelConfig(bite_planes=('LBITE',))
    with pytest.raises(ConfigError, match=r'h_s: 0.5 is out of range; allowed \(0.0, 0.01\]'):
        Simulator(HEMI, h_s=0.5)
    with pytest.raises(ConfigError, match=r'model.scarr: unknown key; allowed keys are \['):
        dataclass_from_mapping(ModelConfig, {'scarr': 'none'}, 'model')
    with pytest.raises(ConfigError, match=r'model.muscle_damping_Ns_per_m: expected a number'):
        dataclass_from_mapping(ModelConfig, {'muscle_damping_Ns_per_m': 'lots'}, 'model')
    bad = tmp_path / 'bad.yaml'
    bad.write_text('model: [unclosed\n')
    with pytest.raises(ConfigError, match=r'bad.yaml: malformed YAML at line 2'):
        load_yaml(bad)


def test_malformed_model_data_is_refused(monkeypatch):
    import jaw_sim.model as model_module
    broken = dict(model_module.model_data())
    broken['damping'] = {}
    monkeypatch.setattr(model_module, 'model_data', lambda: broken)
    with pytest.raises(ModelError, match=r"model.json: missing field 'damping.jaw_translational_Ns_per_m'"):
        model_module.build_model()
