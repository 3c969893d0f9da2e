"""jaw_tasks.study.spec: expansion, content hashes, bad specs named, the shipped study files."""
from __future__ import annotations

import numpy as np
import pytest
import yaml

from jaw_sim.errors import ConfigError
from jaw_sim.model import build_model
from jaw_tasks.study.kinds import expand_study
from jaw_tasks.study.spec import load_study
from tests.support.paths import REPO_ROOT
from tests.support.study_cases import tiny_spec


def test_expansion_crosses_grids_cohort_tasks_and_controllers():
    spec = {'study': 's', 'seed': 11,
            'patients': [{'name': 'a'},
                         {'name': 'b', 'model': {'scar_pre_stretch_m': {'values': [0.0, 0.01, 0.02]}},
                          'controller_model': {'fragment_mass': 'repo_as_coded_200g'}},
                         {'name': 'r', 'samples': 4,
                          'model': {'scar_stiffness_N_per_m': {'distribution': 'uniform', 'low': 100.0, 'high': 300.0},
                                    'scar_damping_Ns_per_m': {'distribution': 'normal', 'mean': 2.0, 'sd': 0.5}}}],
            'tasks': ['rest_to_open',
                      {'task': 'clench_ip', 'bite_force_N': {'range': {'start': 10, 'stop': 30, 'num': 3}}},
                      {'task': 'clench_dev10', 'capacity': True}],
            'controllers': [{'name': 'paper'}, {'name': 'l2', 'settings': {'w_l2': {'values': [0.05, 0.2]}}}]}
    study = expand_study(spec)
    patients = 1 + 3 + 4
    assert len(study.runs) == patients * 3 * (1 + 3 + 1)
    assert [r.index for r in study.runs] == list(range(len(study.runs)))
    assert len({r.hash for r in study.runs}) == len(study.runs)
    b1 = [r for r in study.runs if r.patient == 'b[1]' and r.controller == 'l2[1]' and r.task.task == 'rest_to_open']
    assert len(b1) == 1
    config = b1[0].run_config()
    assert config.model.scar_pre_stretch_m == 0.01 and config.controller.w_l2 == 0.2
    assert config.controller_model.fragment_mass == 'repo_as_coded_200g'
    assert config.controller_model.scar_pre_stretch_m == 0.01  # the controller's model is the patient's, overridden
    # one generator per study seed, drawn in file order: stiffness for all samples, then damping
    rng = np.random.default_rng(11)
    k, d = rng.uniform(100.0, 300.0, 4), rng.normal(2.0, 0.5, 4)
    drawn = [(r.run_config().model.scar_stiffness_N_per_m, r.run_config().model.scar_damping_Ns_per_m)
             for r in study.runs
             if r.patient.startswith('r[') and r.controller == 'paper' and r.task.task == 'rest_to_open']
    assert drawn == list(zip(k.tolist(), d.tolist()))
    bites = sorted({r.task.options.get('bite_force_N') for r in study.runs if r.task.task == 'clench_ip'})
    assert bites == [10.0, 20.0, 30.0]
    stiff = next(r for r in study.runs if r.patient == 'b[0]')
    assert stiff.overrides['model.scar_pre_stretch_m'] == 0.0


def test_hash_is_the_content():
    a, b = expand_study(tiny_spec()), expand_study(tiny_spec())
    assert [r.hash for r in a.runs] == [r.hash for r in b.runs]
    c = expand_study(tiny_spec(h_s=0.002))
    assert not {r.hash for r in a.runs} & {r.hash for r in c.runs}


@pytest.mark.parametrize('change, message', [
    ({'kind': 'maps'}, r"kind: 'maps' is not allowed; choose one of \['runs', 'bite_force_map', 'sensitivity'\]"),
    ({'patients': [{'name': 'p', 'model': {'scar_stiffness_N_per_m': -5.0}}]},
     r"patient 'p', controller 'strict'.model.scar_stiffness_N_per_m: -5.0 is out of range; allowed \[0.0, 4000.0\]"),
    ({'patients': [{'name': 'p', 'model': {'fragment_mas': 'x'}}]}, r'model.fragment_mas: unknown key'),
    ({'patients': [{'name': 'p', 'samples': 2, 'model': {'scar_damping_Ns_per_m': {'distribution': 'beta'}}}]},
     r"scar_damping_Ns_per_m.distribution: 'beta' is not allowed"),
    ({'patients': [{'name': 'p',
                    'model': {'scar_damping_Ns_per_m': {'distribution': 'uniform', 'low': 0, 'high': 1}}}]},
     r'patients\[0\] \(p\).samples: random fields'),
    ({'patients': [{'name': 'p', 'model': {'gravity': {'range': {'start': 0, 'stop': 1, 'num': 0}}}}]},
     r'model.gravity.range.num: expected an integer >= 1, got 0'),
    ({'tasks': [{'task': 'rest_to_open', 'capacity': True}]}, r"tasks\[0\].capacity: 'rest_to_open' is not a clench"),
    ({'tasks': ['chew']}, r"tasks\[0\].task: 'chew' is not allowed"),
    ({'tasks': [{'task': 'clench_ip', 'bite_force_N': -3}]}, r'tasks\[0\].bite_force_N: -3.0 is out of range'),
    ({'seed': -1}, r'seed: expected an integer >= 0, got -1'),
    ({'controllers': [{'name': 'd', 'settings': {'solver': 'daqp'}}]},
     r"controller 'd'.kernel: 'compiled' .* got 'daqp' \(use kernel 'fused' for it\)"),
    ({'kernel': 'fast'}, r"kernel: 'fast' is not allowed"),
    ({'patients': [{'name': 'p', 'bounds': {'RDI': [0.0, 1.5]}}]},
     r'controller.bounds\[RDI\]\[1\]: 1.5 is out of range'),
])
def test_bad_specs_name_the_field_and_value(change, message):
    with pytest.raises(ConfigError, match=message):
        expand_study(tiny_spec(**change))


def test_a_study_of_daqp_states_the_fused_kernel():
    study = expand_study(tiny_spec(kernel='fused', controllers=[{'name': 'd', 'settings': {'solver': 'daqp'}}]))
    config = study.runs[0].run_config()
    assert (config.kernel, config.controller.solver) == ('fused', 'daqp')
    default = expand_study(tiny_spec()).runs[0].run_config()
    assert (default.kernel, default.controller.solver) == ('compiled', 'active_set')


def test_load_study_names_the_file(tmp_path):
    path = tmp_path / 'bad.yaml'
    path.write_text(yaml.safe_dump(tiny_spec(seed='x')))
    with pytest.raises(ConfigError, match=r'bad.yaml.seed: expected an integer >= 0'):
        load_study(path)


def test_shipped_studies_expand_as_documented() -> None:
    """config/studies: the bite-force map is a grid of at least 5 openings x 7 deviations (plus the paper's
    postures); the sensitivity study sweeps every unknown of docs/studies.md once, posterior wall included."""
    root = REPO_ROOT / 'config' / 'studies'
    bfm = load_study(root / 'bite_force_map.yaml')
    grid = {(r.task.posture['opening_mm'], r.task.posture['deviation_mm']) for r in bfm.runs if r.task.posture}
    assert len({o for o, _ in grid}) >= 5 and len({d for _, d in grid}) >= 7
    assert all(r.task.capacity for r in bfm.runs)
    sens = load_study(root / 'sensitivity.yaml')
    swept = {key for r in sens.runs for key in r.overrides}
    assert {'model.scar_stiffness_N_per_m', 'model.scar_pre_stretch_m', 'model.scar_damping_Ns_per_m',
            'model.scar_jaw_point_m', 'model.scar', 'model.fragment_mass', 'model.rmy', 'model.joint',
            'model.posterior_wall'} <= swept
    absent = [r for r in sens.runs if r.overrides.get('model.posterior_wall') == 'absent']
    assert len(absent) == 4
    assert 'RPOST' not in build_model(absent[0].run_config().model).constraint_names
