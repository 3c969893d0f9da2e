"""Studies: expansion and validation of study files, the Dask runner, resume, the distributed path."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from jaw_sim.errors import ConfigError
from jaw_sim.model import build_model
from jaw_tasks.study.kinds import expand_study
from jaw_tasks.study.runner import run_study
from jaw_tasks.study.spec import load_study

ROOT = Path(__file__).resolve().parents[1]
VENV_BIN = Path(sys.executable).parent
SHORT = {'duration_s': 0.06, 'force_ramp_s': 0.03}
#: Columns that differ between two runs of the same study (timings).
TIMING = ('wall_time_s',)


def tiny_spec(**extra: object) -> dict:
    """Two patients x two tasks (one failing: its controller refuses the DEV15 target), 4 runs."""
    spec = {'study': 'tiny', 'seed': 5,
            'patients': [{'name': 'paper'},
                         {'name': 'stiff', 'model': {'scar_stiffness_N_per_m': 400.0}, 'bounds': {'RDI': [0.0, 0.3]}}],
            'tasks': [{'task': 'clench_ip', 'bite_force_N': 20.0, **SHORT}, {'task': 'clench_dev15', **SHORT}],
            'controllers': [{'name': 'strict', 'settings': {'max_target_displacement_m': 0.005}}]}
    spec.update(extra)
    return spec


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
    ({'patients': [{'name': 'p', 'bounds': {'RDI': [0.0, 1.5]}}]},
     r'controller.bounds\[RDI\]\[1\]: 1.5 is out of range'),
])
def test_bad_specs_name_the_field_and_value(change, message):
    with pytest.raises(ConfigError, match=message):
        expand_study(tiny_spec(**change))


def test_load_study_names_the_file(tmp_path):
    path = tmp_path / 'bad.yaml'
    path.write_text(yaml.safe_dump(tiny_spec(seed='x')))
    with pytest.raises(ConfigError, match=r'bad.yaml.seed: expected an integer >= 0'):
        load_study(path)


def _table(out: Path) -> pd.DataFrame:
    return pd.read_parquet(out / 'results.parquet')


def _same_values(a: pd.DataFrame, b: pd.DataFrame) -> None:
    keep = [c for c in a.columns if c not in TIMING]
    assert sorted(keep) == sorted(c for c in b.columns if c not in TIMING)
    pd.testing.assert_frame_equal(a[keep].reset_index(drop=True), b[keep].reset_index(drop=True), check_exact=True)


@pytest.fixture(scope='module')
def local_table(tmp_path_factory) -> pd.DataFrame:
    """The tiny study on the default local cluster (2 worker processes)."""
    out = tmp_path_factory.mktemp('local')
    result = run_study(expand_study(tiny_spec()), out, workers=2, show_progress=False)
    assert (result.n_ok, result.n_failed) == (2, 2)
    return _table(out)


def test_failing_run_is_in_the_table_with_its_error(local_table):
    assert len(local_table) == 4 and local_table['hash'].is_unique
    failed = local_table[local_table['status'] == 'failed']
    assert set(failed['task_name']) == {'clench_dev15'}  # the 15 mm target is beyond the controller's limit
    assert failed['error'].str.contains('TargetError').all()
    ok = local_table[local_table['status'] == 'ok']
    assert np.allclose(ok['bite_force_target_N'], 20.0) and ok['RDI_peak_pct'].notna().all()
    stiff = ok[ok['patient'] == 'stiff']
    assert (stiff['RDI_peak_pct'] <= 30.0 + 1e-9).all() and (stiff['model.scar_stiffness_N_per_m'] == 400.0).all()


def test_same_spec_and_seed_give_identical_values(local_table, tmp_path):
    run_study(expand_study(tiny_spec()), tmp_path, workers=1, show_progress=False)
    _same_values(local_table, _table(tmp_path))
    series = pd.read_csv(tmp_path / _table(tmp_path)['timeseries_path'].iloc[0])
    assert len(series) == 60  # 0.06 s at 1 ms


def _env() -> dict[str, str]:
    return {**os.environ, 'PYTHONPATH': str(ROOT)}


def test_killed_study_resumes_and_runs_every_run_once(tmp_path):
    spec = tiny_spec(patients=[{'name': 'p', 'model': {'scar_pre_stretch_m': {'range': {'start': 0.0, 'stop': 0.02,
                                                                                      'num': 6}}}}],
                     tasks=[{'task': 'clench_ip', 'bite_force_N': 20.0, 'duration_s': 1.0, 'force_ramp_s': 0.1}])
    path = tmp_path / 'kill.yaml'
    path.write_text(yaml.safe_dump(spec))
    out = tmp_path / 'out'
    command = [sys.executable, '-m', 'jaw_tasks.app.cli', 'study', str(path), '--out', str(out), '--workers', '1',
               '--quiet', '--no-report']
    proc = subprocess.Popen(command, env=_env(), start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 240
        while len(list((out / 'parts').glob('*.parquet'))) < 2:
            assert proc.poll() is None, 'the study ended before it could be killed'
            assert time.monotonic() < deadline, 'no run finished in time'
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the study process and its Dask workers (its own session)
        proc.wait()
    before = {p.name: p.stat().st_mtime_ns for p in (out / 'parts').glob('*.parquet')}
    assert 2 <= len(before) < 6
    done = subprocess.run(command, env=_env(), capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert f'{len(before)} already done' in done.stdout
    table = _table(out)
    assert len(table) == 6 and table['hash'].is_unique and (table['status'] == 'ok').all()
    assert {p.name: p.stat().st_mtime_ns for p in (out / 'parts').glob('*.parquet') if p.name in before} == before


def test_existing_dask_cluster_gives_the_same_table(local_table, tmp_path):
    dask = str(VENV_BIN / 'dask')
    scheduler_file = tmp_path / 'scheduler.json'
    procs = [subprocess.Popen([dask, 'scheduler', '--host', '127.0.0.1', '--port', '0', '--no-dashboard',
                               '--scheduler-file', str(scheduler_file)], env=_env(), stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)]
    try:
        deadline = time.monotonic() + 60
        while not scheduler_file.exists():
            assert time.monotonic() < deadline and procs[0].poll() is None, 'scheduler did not start'
            time.sleep(0.1)
        time.sleep(0.2)
        address = yaml.safe_load(scheduler_file.read_text())['address']
        assert address.startswith('tcp://127.0.0.1:')
        for _ in range(2):
            procs.append(subprocess.Popen([dask, 'worker', address, '--host', '127.0.0.1', '--no-dashboard',
                                           '--nthreads', '1', '--nworkers', '1'], env=_env(),
                                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        from dask.distributed import Client

        with Client(address, timeout='30s') as client:
            client.wait_for_workers(2, timeout=120)
            hosts = {w['host'] for w in client.scheduler_info()['workers'].values()}
        assert hosts == {'127.0.0.1'}
        out = tmp_path / 'out'
        command = [sys.executable, '-m', 'jaw_tasks.app.cli', 'study', str(tmp_path / 'tiny.yaml'), '--out', str(out),
                   '--scheduler', address, '--quiet', '--no-report']
        (tmp_path / 'tiny.yaml').write_text(yaml.safe_dump(tiny_spec()))
        done = subprocess.run(command, env=_env(), capture_output=True, text=True, timeout=300)
        assert done.returncode == 1, done.stderr  # exit 1: the table has failed runs
        _same_values(local_table, _table(out))
    finally:
        for proc in reversed(procs):
            proc.terminate()
        for proc in reversed(procs):
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


# --------------------------------------------------------------------------- bite-force maps

def test_grid_postures_keep_the_condyle_on_its_joint_and_pass_through_dev10_dev15():
    from jaw_sim.evaluation import Evaluator
    from jaw_sim.model import ModelConfig, build_model
    from jaw_tasks.core.postures import posture
    from jaw_tasks.study.postures import bolus_offset_m, grid_posture

    for name, deviation in (('DEV10', 10.0), ('DEV15', 15.0), ('IP', 0.0)):
        grid, data = grid_posture(0.0, deviation), posture(name)
        assert np.allclose(grid.R, data.R, atol=1e-12, rtol=0) and np.allclose(grid.p_m, data.p_m, atol=1e-12, rtol=0)
    for opening, deviation in ((0.0, 5.0), (8.0, 0.0), (12.0, -6.0), (20.0, 15.0)):
        pose = grid_posture(opening, deviation)
        model = build_model(ModelConfig(bite_planes=('RBITE',), bite_plane_offset_m=bolus_offset_m(opening, deviation)))
        ev = Evaluator(model).evaluate(pose.state(model), 1e-3)
        assert np.abs(ev.violation_m).max() < 1e-12, (opening, deviation)  # TMJ, posterior wall, bite plane (bolus)
        incisor = model.body_points_m[model.point_index('lower_incisor')]
        moved_m = np.linalg.norm(pose.point_m(incisor) - incisor)
        assert moved_m >= 1e-3 * max(opening, abs(deviation)) - 1e-12
        assert np.sign(pose.point_m(incisor)[0] - incisor[0]) == np.sign(deviation)  # + = to the left


def test_bite_force_map_equals_find_capacity_at_the_same_postures(tmp_path):
    from jaw_tasks.core.capacity import find_capacity
    from jaw_tasks.study.postures import grid_posture

    spec = {'study': 'map', 'kind': 'bite_force_map', 'patients': [{'name': 'paper'}],
            'grid': {'opening_mm': [0.0, 6.0], 'deviation_mm': {'values': [15.0]}}, 'save_series': False}
    study = expand_study(spec)
    assert len(study.runs) == 2 and study.runs[1].run_config().model.bite_plane_offset_m > 1e-3
    (tmp_path / 'map.yaml').write_text(yaml.safe_dump(spec))
    out = tmp_path / 'out'
    table = _table(run_study(study, out, workers=2, show_progress=False, source=tmp_path / 'map.yaml').table.parent)
    assert (table['status'] == 'ok').all()
    for run in study.runs:
        direct = find_capacity('clench_ip', run.run_config(), at=grid_posture(**run.task.posture))
        row = table[table['hash'] == run.hash].iloc[0]
        assert row['capacity_N'] == direct.capacity_N and row['capacity_limit_N'] == direct.limit_N
        assert 50.0 < direct.capacity_N < direct.limit_N <= direct.capacity_N + 1.0  # a real limit, to 1 N
    # the row's metrics are those of the library run at the capacity (taken from the held trial, no rerun)
    from jaw_tasks.core.loop import run_task
    from jaw_tasks.core.tasks import clench
    from jaw_tasks.study.execute import metric_columns

    config = run.run_config()
    task = clench(grid_posture(**run.task.posture), config.model, bite_force_N=direct.capacity_N)
    expected = metric_columns(run_task(task, config), task.force_ramp_s - 0.5 * config.h_s)
    assert {k: row[k] for k in expected} == expected
    from jaw_tasks.study.report import write_study_report

    report = write_study_report(out).read_text()
    assert (out / 'bite_force_map.png').stat().st_size > 10_000
    for value in table['capacity_N']:
        assert f'{value:.1f}' in report  # the heat map's table


def test_target_noise_is_seeded_gaussian_and_part_of_the_run():
    from jaw_tasks.core.tasks import make_task
    from jaw_tasks.study.noise import with_target_noise

    task = make_task('clench_ip', bite_force_N=20.0, **SHORT)
    noisy = with_target_noise(task, 1e-4, 5)
    offsets = np.array([noisy.target(i * 1e-3, 1e-3).frame.p_m - task.target(i * 1e-3, 1e-3).frame.p_m
                        for i in range(2000)])
    assert abs(offsets.mean()) < 1e-5 and abs(offsets.std() - 1e-4) < 5e-6  # N(0, sigma) per axis
    again = with_target_noise(task, 1e-4, 5).target(0.017, 1e-3).frame.p_m
    assert np.array_equal(again, noisy.target(0.017, 1e-3).frame.p_m)
    study = expand_study(tiny_spec(patients=[{'name': 'n', 'target_noise_m': {'values': [0.0, 1e-4]}}],
                                   tasks=[{'task': 'clench_ip', 'bite_force_N': 20.0, **SHORT}]))
    quiet, loud = study.runs
    assert (quiet.target_noise_m, loud.target_noise_m, loud.noise_seed) == (0.0, 1e-4, 5) and quiet.hash != loud.hash
    with pytest.raises(ConfigError, match=r"patient 'n'.target_noise_m: a capacity search runs without"):
        expand_study(tiny_spec(patients=[{'name': 'n', 'target_noise_m': 1e-4}],
                               tasks=[{'task': 'clench_ip', 'capacity': True}]))
    with pytest.raises(ConfigError, match=r"patient 'n'.target_noise_m: 0.1 is out of range"):
        expand_study(tiny_spec(patients=[{'name': 'n', 'target_noise_m': 0.1}]))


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


@pytest.mark.slow  # two worker restarts
def test_a_run_whose_worker_keeps_dying_is_retried_then_recorded_as_failed(tmp_path):
    import threading

    import dask
    from dask.distributed import Client, LocalCluster
    from distributed.comm.core import CommClosedError

    spec = tiny_spec(patients=[{'name': 'paper'}], save_series=False,
                     tasks=[{'task': 'clench_ip', 'bite_force_N': 20.0, 'duration_s': 5.0, 'force_ramp_s': 0.1}])
    study = expand_study(spec)
    with dask.config.set({'distributed.scheduler.allowed-failures': 1}):
        cluster = LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host='127.0.0.1',
                               dashboard_address=None, silence_logs=50)
    killed: list[int] = []
    try:
        with Client(cluster) as client:
            result: dict = {}
            thread = threading.Thread(target=lambda: result.update(
                r=run_study(study, tmp_path, scheduler=cluster.scheduler_address, show_progress=False)))
            thread.start()
            deadline = time.monotonic() + 240
            while thread.is_alive() and time.monotonic() < deadline:
                busy = [w for w, keys in client.processing().items() if keys]
                if busy:
                    try:
                        pid = client.run(os.getpid, workers=busy)[busy[0]]
                    except (OSError, CommClosedError):  # the worker just died; its replacement comes
                        continue
                    if pid not in killed:
                        time.sleep(0.5)  # let the run start
                        os.kill(pid, signal.SIGKILL)  # the worker process of this test's own cluster
                        killed.append(pid)
                time.sleep(0.1)
            thread.join(timeout=60)
    finally:
        cluster.close()
    assert not thread.is_alive()
    assert len(killed) == 2  # one retry (allowed-failures 1), then no more
    row = _table(tmp_path).iloc[0]
    assert row['status'] == 'failed' and 'KilledWorker' in row['error']
    assert result['r'].n_failed == 1


def test_default_local_cluster_listens_on_loopback_only():
    import psutil

    from jaw_tasks.study.runner import dask_client

    client, cluster = dask_client(None, 2)
    try:
        pids = {os.getpid(), *client.run(os.getpid).values()}
        pids |= {c.pid for c in psutil.Process().children(recursive=True)}
        listening = [c.laddr for pid in pids for c in psutil.Process(pid).net_connections(kind='inet')
                     if c.status == psutil.CONN_LISTEN]
    finally:
        client.close()
        cluster.close()
    assert len(listening) >= 3  # scheduler, its HTTP server, the workers
    assert {a.ip for a in listening} == {'127.0.0.1'}


def test_sensitivity_effects_are_the_outputs_range_over_each_sweep(tmp_path):
    from jaw_tasks.study.report import sensitivity_effects, write_study_report

    spec = {'study': 'sens', 'kind': 'sensitivity', 'baseline': {'model': {'scar_stiffness_N_per_m': 200.0}},
            'parameters': {'model.scar_pre_stretch_m': {'values': [0.0, 0.02]},
                           'bounds.RSM': {'values': [[0.0, 0.2]]}},
            'tasks': [{'task': 'clench_ip', 'bite_force_N': 60.0, **SHORT}], 'save_series': False}
    (tmp_path / 'sens.yaml').write_text(yaml.safe_dump(spec))
    study = expand_study(spec)
    assert [r.patient for r in study.runs] == ['baseline', 'model.scar_pre_stretch_m=0.0',
                                              'model.scar_pre_stretch_m=0.02', 'bounds.RSM=[0.0, 0.2]']
    out = tmp_path / 'out'
    table = _table(run_study(study, out, workers=1, show_progress=False, source=tmp_path / 'sens.yaml').table.parent)
    effects = sensitivity_effects(table)
    rsm = effects[(effects['parameter'] == 'bounds.RSM') & (effects['output'] == 'RDI peak (%)')]
    assert len(rsm) == 1
    peaks = dict(zip(table['patient'], table['RDI_peak_pct']))
    expected = abs(peaks['bounds.RSM=[0.0, 0.2]'] - peaks['baseline'])
    assert rsm['range'].iloc[0] == pytest.approx(expected, abs=1e-12)
    stretch = effects[(effects['parameter'] == 'model.scar_pre_stretch_m') & (effects['output'] == 'RSP peak (%)')]
    values = [peaks_ for peaks_ in table[table['sensitivity.parameter'] != 'bounds.RSM']['RSP_peak_pct']]
    assert stretch['range'].iloc[0] == pytest.approx(max(values) - min(values), abs=1e-12)
    write_study_report(out)
    assert (out / 'tornado.png').stat().st_size > 10_000


def test_shipped_studies_expand_as_documented() -> None:
    """config/studies: the bite-force map is a grid of at least 5 openings x 7 deviations (plus the paper's
    postures); the sensitivity study sweeps every unknown of docs/studies.md once, posterior wall included."""
    root = Path(__file__).resolve().parents[1] / 'config' / 'studies'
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
