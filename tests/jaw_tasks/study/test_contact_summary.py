"""The one-sided / activation-dynamics table of a study folder: its cells against the runs' own series."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from jaw_inverse.settings import ControllerConfig
from jaw_sim.model import ModelConfig
from jaw_tasks.core.errors import TaskError
from jaw_tasks.core.loop import RunConfig, run_task
from jaw_tasks.core.one_sided import one_sided_model
from jaw_tasks.core.tasks import make_task
from jaw_tasks.study.contact_summary import PAIRS, contact_table, main

ONE_SIDED = ('RTMJ', 'RPOST', 'RBITE')
CONTROLLERS = {'paper': ControllerConfig(solver='daqp'),
               'one_sided': ControllerConfig(solver='daqp', unilateral_constraints=ONE_SIDED),
               'paper_activation': ControllerConfig(solver='daqp', activation_dynamics='first_order'),
               'one_sided_activation': ControllerConfig(solver='daqp', unilateral_constraints=ONE_SIDED,
                                                        activation_dynamics='first_order')}


@pytest.fixture(scope='module')
def study_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A study folder as the runner writes it: the four matched pairs of a short IP clench, and a capacity row."""
    root = tmp_path_factory.mktemp('study')
    (root / 'series').mkdir()
    rows = []
    for _, suffix, controller in PAIRS:
        model = one_sided_model(ModelConfig()) if suffix else ModelConfig()
        series = run_task(make_task('clench_ip', model, duration_s=0.06, force_ramp_s=0.03),
                          RunConfig(model=model, controller=CONTROLLERS[controller], kernel='fused'))
        path = f'series/{controller}.csv'
        series.to_csv(root / path)
        common = {'patient': 'hemi' + suffix, 'controller': controller, 'status': 'ok', 'error': ''}
        rows.append({**common, 'task': 'clench_ip', 'capacity_search': False, 'capacity_N': np.nan,
                     'timeseries_path': path})
        rows.append({**common, 'task': 'capacity clench_ip', 'capacity_search': True, 'capacity_N': 250.0 + len(rows),
                     'timeseries_path': ''})
    pd.DataFrame(rows).to_parquet(root / 'results.parquet')
    return root


def test_cells_give_peak_activation_rtmj_minimum_and_incisor_error(study_dir: Path):
    lines = contact_table(study_dir).splitlines()
    assert lines[0] == '| task | ' + ' | '.join(title for title, _, _ in PAIRS) + ' |'
    clench = [c.strip() for c in lines[2].split('|')[2:-1]]
    for text, (_, _, controller) in zip(clench, PAIRS):
        series = pd.read_csv(study_dir / 'series' / f'{controller}.csv')
        peak = 100 * series[[c for c in series.columns if c.startswith('activation.')]].to_numpy().max()
        assert text.startswith(f'{peak:.0f}') and f'{series["constraint_force_N.RTMJ"].min():.2f} N' in text
        assert ('/' in text.split('%')[0]) == controller.endswith('activation')  # the peak excitation
    assert float(clench[0].split('·')[1].split()[0]) < 0.0  # the paper's joint pulls at the IP clench
    assert float(clench[1].split('·')[1].split()[0]) >= 0.0  # the one-sided one does not
    assert lines[3] == '| capacity clench_ip | 251.0 N | 253.0 N | 255.0 N | 257.0 N |'


def test_a_missing_pair_or_folder_is_refused(study_dir: Path, tmp_path: Path, capsys):
    with pytest.raises(TaskError, match="no run of 'clench_ip' for patient 'other'"):
        contact_table(study_dir, 'other')
    assert main([str(tmp_path)]) == 2 and 'not a study folder' in capsys.readouterr().err
