"""jaw_tasks.study.runner on a real Dask cluster: failures, seeds, resume, retries, loopback only."""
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

from jaw_tasks.study.kinds import expand_study
from jaw_tasks.study.runner import run_study
from tests.support.paths import checkout_env
from tests.support.study_cases import _table, tiny_spec

VENV_BIN = Path(sys.executable).parent


#: Columns that differ between two runs of the same study (timings).
TIMING = ('wall_time_s',)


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


def _env() -> dict[str, str]:
    return checkout_env()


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
