"""jaw_tasks.validation.setups: exciter groups and excitation inputs equal what ArtiSynth recorded."""
from __future__ import annotations

import numpy as np
import pytest

from jaw_tasks.io.artisynth_probes import read_probe_data
from jaw_tasks.validation.runs_inverse import exciter_matrix
from jaw_tasks.validation.setups import reference_dir


def test_exciter_groups_reach_the_right_muscles():
    lines = ('lat', 'rat', 'lam', 'ram', 'lpm', 'rpm', 'rip', 'rsp', 'rmp', 'rad')
    m = exciter_matrix(('bi_my', 'bi_open', 'bi_close', 'bi_at'), lines)
    assert {lines[i] for i in np.flatnonzero(m[:, 0])} == {'lam', 'ram', 'lpm', 'rpm'}
    assert {lines[i] for i in np.flatnonzero(m[:, 1])} == {'lam', 'ram', 'lpm', 'rpm', 'rip', 'rsp', 'rad'}
    assert {lines[i] for i in np.flatnonzero(m[:, 2])} == {'lat', 'rat', 'rmp'}
    assert m[:, 3].sum() == 2.0


@pytest.mark.parametrize('folder, art', [('hingeopenchew', '1hingeopenchew.art'), ('leftchew', 'leftchew.art')])
def test_excitation_inputs_match_the_net_excitations_artisynth_recorded(folder, art):
    """Our reading of the input probes (start, time scale, cubic) against ArtiSynth's own 2-decimal record."""
    from jaw_sim.model import build_model
    from jaw_tasks.io.artisynth_probes import read_probe_definitions
    from jaw_tasks.validation.runs_forward import excitation_inputs, probe_values
    from jaw_tasks.validation.setups import JAW_LARYNX_DEMO
    inputs, ignored = excitation_inputs(folder, art, build_model(JAW_LARYNX_DEMO))
    record = read_probe_data(reference_dir() / folder / 'musclesExcitation.raw')
    names = next(p for p in read_probe_definitions(reference_dir() / folder / art)
                 if p.attached_file == 'musclesExcitation.raw').component_names
    compared = 0
    for j, name in enumerate(names):
        key = {'ram': 'RMY', 'lam': 'LMY'}.get(name, name)
        if key in inputs:
            ours = probe_values(inputs[key], record.times_s)
            assert np.sqrt(np.mean((ours - record.values[:, j]) ** 2)) < 0.015, name  # measured <= 0.0127
            compared += 1
        else:  # hyoid-only muscles (posterior digastric, stylo-, sternohyoid) or an inactive probe
            assert name[1:] in ('pd', 'sh', 'steh') or not record.values[:, j].any(), name
    assert compared == (22 if folder == 'leftchew' else 7) and len(ignored) == 4
