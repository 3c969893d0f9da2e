"""jaw_tasks.study.record: each recorded run has a bag equal to the library run."""
from __future__ import annotations

import os
from pathlib import Path

import pytest

from jaw_tasks.study.kinds import expand_study
from jaw_tasks.study.runner import run_study
from tests.support.study_cases import SHORT, _table, tiny_spec


@pytest.mark.slow  # a ROS graph run inside a Dask worker
def test_record_gives_each_run_a_bag_equal_to_the_library_run(tmp_path):
    from jaw_tasks.bag.reader import read_bag

    spec = tiny_spec(patients=[{'name': 'paper'}], tasks=[{'task': 'clench_ip', 'bite_force_N': 20.0, **SHORT}],
                     controllers=None)
    spec.pop('controllers')
    result = run_study(expand_study(spec), tmp_path, workers=1, show_progress=False, record=True)
    row = _table(result.table.parent).iloc[0]
    assert row['status'] == 'ok', row['error']
    assert row['graph_max_activation_diff'] == 0.0  # the graph reproduces the library loop bit for bit
    assert 1 <= row['ros_domain_id'] <= 232 and str(int(row['ros_domain_id'])) != os.environ.get('ROS_DOMAIN_ID')
    contents = read_bag(Path(row['bag_path']))
    assert contents.message_count('/jaw/activations') >= 60
