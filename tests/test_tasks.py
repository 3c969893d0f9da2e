"""Postures, trajectories and tasks."""
from __future__ import annotations

import numpy as np
import pytest

from jaw_sim.model import ModelConfig, posture_data
from jaw_sim.rotations import log_so3
from jaw_tasks.core.errors import TaskError
from jaw_tasks.core.postures import POSTURES, posture
from jaw_tasks.core.tasks import PAPER_BITE_FORCE_N, make_task
from jaw_tasks.core.trajectories import PoseTrajectory, quintic


def test_rest_is_the_zero_activation_equilibrium_and_matches_the_data():
    rest = posture('REST')
    data = posture_data()['REST']['rest_solutions']['paper_single_spring_recommended']
    incisor_b = np.array(posture_data()['IP']['lower_incisor_m'])
    assert np.linalg.norm(rest.point_m(incisor_b) - np.array(data['lower_incisor_m'])) < 1e-6
    assert np.linalg.norm(log_so3(np.array(data['R']).T @ rest.R)) < 1e-5


def test_rest_depends_on_the_scar_model():
    no_scar = posture('REST', ModelConfig(scar='none'))
    data = posture_data()['REST']['rest_solutions']['no_scar']
    incisor_b = np.array(posture_data()['IP']['lower_incisor_m'])
    assert np.linalg.norm(no_scar.point_m(incisor_b) - np.array(data['lower_incisor_m'])) < 0.5e-3


def test_quintic_profile_and_geodesic_interpolation():
    assert quintic(0.0) == 0.0 and quintic(1.0) == 1.0 and quintic(0.5) == 0.5
    h = 1e-6
    assert abs(quintic(h) / h) < 1e-9 and abs((1 - quintic(1 - h)) / h) < 1e-9  # zero end velocity
    start, end = posture('DEV15'), posture('OPEN')
    traj = PoseTrajectory(start, end, 0.5)
    R0, p0 = traj.pose_at(0.0)
    R1, p1 = traj.pose_at(0.5)
    np.testing.assert_allclose(R0, start.R, atol=1e-14)
    np.testing.assert_allclose(R1, end.R, atol=1e-12)
    np.testing.assert_allclose(p1, end.p_m, atol=1e-15)
    Rm, pm = traj.pose_at(0.25)
    # Half way in time is half way along the geodesic: equal angles to both ends.
    a = np.linalg.norm(log_so3(Rm @ start.R.T))
    b = np.linalg.norm(log_so3(end.R @ Rm.T))
    assert abs(a - b) < 1e-12
    np.testing.assert_allclose(pm, 0.5 * (start.p_m + end.p_m), atol=1e-15)
    target = traj.frame_target(0.25, 1e-3)
    R2, p2 = traj.pose_at(0.251)
    np.testing.assert_allclose(target.v_m_s, (p2 - pm) / 1e-3, rtol=1e-12)


def test_tasks_and_their_errors():
    clench = make_task('clench_dev10')
    assert clench.bite_force_N == PAPER_BITE_FORCE_N['DEV10'] and clench.is_clench
    assert clench.model_config(ModelConfig()).bite_planes == ('RBITE',)
    assert clench.bite_target_N(0.0) == 0.0 and clench.bite_target_N(clench.force_ramp_s) == clench.bite_force_N
    move = make_task('rest_to_open')
    assert move.n_steps(1e-3) == 500 and not move.is_clench
    assert set(POSTURES) == {'IP', 'OPEN', 'CLOSE', 'DEV15', 'DEV10', 'REST'}
    with pytest.raises(TaskError, match=r"task: unknown 'chew'; known tasks are \["):
        make_task('chew')
    with pytest.raises(TaskError, match=r"posture: unknown 'WIDE'"):
        posture('WIDE')
    with pytest.raises(TaskError, match=r"task 'rest_to_open': bad option"):
        make_task('rest_to_open', bite_force_N=3.0)


def test_cli_task_names_are_the_registered_tasks():
    from jaw_tasks.app.commands_run import TASK_NAMES
    from jaw_tasks.core.tasks import TASKS
    assert TASK_NAMES == tuple(sorted(TASKS))


def test_cli_refuses_graph_options_without_ros(tmp_path, capsys):
    from jaw_tasks.app.cli import main
    assert main(['run', 'rest_to_open', '--no-ros', '--realtime', '--out', str(tmp_path / 'o')]) == 2
    assert '--processes and --realtime need the ROS graph' in capsys.readouterr().err
    assert main(['run', 'rest_to_open', '--no-ros', '--h-s', '0.5', '--out', str(tmp_path / 'p')]) == 2
    assert 'h_s: 0.5 is out of range' in capsys.readouterr().err
    assert main(['run', 'rest_to_open', '--clock-period-steps', '0', '--out', str(tmp_path / 'q')]) == 2
    assert '--clock-period-steps: 0 is not a whole number >= 1' in capsys.readouterr().err
    assert not (tmp_path / 'q').exists()  # refused before anything is written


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
