"""jaw_tasks.core.timeseries: a time series round-trips through CSV."""
from __future__ import annotations

import numpy as np
import pytest

from jaw_tasks.core.errors import TaskError
from jaw_tasks.core.tasks import make_task


def test_time_series_csv_round_trip(tmp_path):
    from jaw_tasks.core.loop import run_task
    from jaw_tasks.core.timeseries import TimeSeries
    series = run_task(make_task('clench_ip', duration_s=0.02, force_ramp_s=0.01))
    path = series.to_csv(tmp_path / 'timeseries.csv')
    back = TimeSeries.from_csv(path, series.activation_names, series.line_names, series.constraint_names)
    assert back.qp_status == series.qp_status and back.n == series.n == 20
    for name, column in series.columns.items():
        np.testing.assert_array_equal(back[name], column, err_msg=name)  # full precision
    with pytest.raises(TaskError, match=r'timeseries.csv: not a time series of this model'):
        TimeSeries.from_csv(path, series.activation_names[:-1], series.line_names, series.constraint_names)


def test_excitations_round_trip_beside_the_activations(tmp_path):
    from jaw_inverse.settings import ControllerConfig
    from jaw_tasks.core.loop import RunConfig, run_task
    from jaw_tasks.core.timeseries import TimeSeries
    config = RunConfig(kernel='fused', controller=ControllerConfig(activation_dynamics='first_order'))
    series = run_task(make_task('rest_to_open', duration_s=0.02), config)
    path = series.to_csv(tmp_path / 'timeseries.csv')
    header = path.read_text().splitlines()[0].split(',')
    assert header.index('excitation.RAT') == header.index('activation.RGH') + 1  # the block beside the activations
    back = TimeSeries.from_csv(path, series.activation_names, series.line_names, series.constraint_names)
    np.testing.assert_array_equal(back['excitation'], series['excitation'])
    assert np.abs(back['excitation'] - back['activation']).max() > 0.01  # not a copy of the activations
