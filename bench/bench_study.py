"""Benchmark of studies (issue 16): capacity search cost, study throughput on 1 and 2 Dask workers.

Run: ``python bench/bench_study.py [--runs N]``. Prints

* the yardstick: one library run (clench at DEV15, the paper's 124 N, 500 steps), median of 3,
  measured at the start and at the end (this machine's speed changes within minutes);
* the capacity search at IP, DEV10 and DEV15: :func:`jaw_tasks.core.capacity.find_capacity`
  (early-stopping trials, capacity estimated from a failing trial) against the plain search it
  replaced (whole runs judged by :func:`held_clench`, bracket by doubling, bisection to 1 N): trials,
  time, capacity difference;
* a bite-force-map study of ``--runs`` capacity searches on a warm local cluster of 1 and of 2
  worker processes, alternated ``--pairs`` times: runs per minute, the speed-up per pair, and the
  cost per run in yardsticks (worker-seconds per run / yardstick);
* the load average before and after (the machine is shared).
"""
from __future__ import annotations

import argparse
import math
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from jaw_tasks.core.capacity import CapacityCriteria, find_capacity, held_clench
from jaw_tasks.core.loop import RunConfig, run_task
from jaw_tasks.core.tasks import make_task
from jaw_tasks.study.kinds import expand_study
from jaw_tasks.study.runner import run_study


def yardstick_s() -> float:
    """Median wall time of one library clench run (DEV15, 124 N, 500 steps), s."""
    task = make_task('clench_dev15')
    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        run_task(task, RunConfig())
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def plain_search(task_name: str, criteria: CapacityCriteria = CapacityCriteria()) -> tuple[float, int]:
    """The search find_capacity replaced: whole runs, doubling/halving bracket, bisection. (capacity N, trials)."""
    config, trials = RunConfig(), [0]

    def held(force: float) -> bool:
        trials[0] += 1
        task = make_task(task_name, bite_force_N=force)
        return held_clench(run_task(task, config), force, task.force_ramp_s - 0.5 * config.h_s, criteria)[0]

    lo, hi, force = 0.0, math.inf, make_task(task_name).bite_force_N
    while lo == 0.0 or hi == math.inf:
        if held(force):
            lo, force = force, 2 * force
        else:
            hi, force = force, force / 2
    while hi - lo > criteria.resolution_N:
        middle = 0.5 * (lo + hi)
        lo, hi = (middle, hi) if held(middle) else (lo, middle)
    return lo, trials[0]


def study_rate(n_runs: int, workers: int) -> tuple[float, float]:
    """(wall s, runs/min) of a bite-force map of ``n_runs`` capacity searches on a warm local cluster."""
    from dask.distributed import Client, LocalCluster

    deviations = np.linspace(0.0, 15.0, n_runs).tolist()
    spec = {'study': 'bench', 'kind': 'bite_force_map', 'patients': [{'name': 'paper'}], 'save_series': False,
            'grid': {'opening_mm': [0.0], 'deviation_mm': deviations}}
    study = expand_study(spec)
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host='127.0.0.1',
                      dashboard_address='127.0.0.1:0', silence_logs=40) as cluster, Client(cluster) as client:
        client.run(lambda: find_capacity('clench_ip'))  # warm every worker: imports, numba caches
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            run_study(study, Path(tmp), scheduler=cluster.scheduler_address, show_progress=False)
            wall = time.perf_counter() - t0
    return wall, 60.0 * n_runs / wall


def main() -> None:
    """Print the tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--runs', type=int, default=16, help='capacity searches in the study (default 16)')
    parser.add_argument('--pairs', type=int, default=2, help='1-worker / 2-worker measurements (default 2)')
    args = parser.parse_args()
    load0 = os.getloadavg()
    find_capacity('clench_ip')  # compile / warm
    y0 = yardstick_s()
    print(f'load average (1, 5, 15 min) at start: {load0[0]:.1f} {load0[1]:.1f} {load0[2]:.1f} '
          f'on {os.cpu_count()} CPUs')
    print(f'yardstick: one library clench run (500 steps) {y0:.3f} s')
    print()
    print(f'{"capacity search":14}{"plain N":>10}{"trials":>8}{"s":>8}{"new N":>10}{"trials":>8}{"s":>8}'
          f'{"|dN|":>7}{"speed-up":>10}')
    for name in ('clench_ip', 'clench_dev10', 'clench_dev15'):
        t0 = time.perf_counter()
        plain_N, plain_trials = plain_search(name)
        t_plain = time.perf_counter() - t0
        t0 = time.perf_counter()
        new = find_capacity(name)
        t_new = time.perf_counter() - t0
        print(f'{name:14}{plain_N:>10.2f}{plain_trials:>8}{t_plain:>8.2f}{new.capacity_N:>10.2f}{len(new.trials):>8}'
              f'{t_new:>8.2f}{abs(new.capacity_N - plain_N):>7.2f}{t_plain / t_new:>9.2f}x')
    print()
    rows = []  # (workers, wall, rate, load) in the order 1, 2, 1, 2, ...: pairs measured back to back
    for _ in range(args.pairs):
        for workers in (1, 2):
            wall, rate = study_rate(args.runs, workers)
            rows.append((workers, wall, rate, os.getloadavg()[0]))
    y1 = yardstick_s()
    yard = 0.5 * (y0 + y1)
    print(f'{"study (" + str(args.runs) + " capacity searches)":36}{"wall s":>8}{"runs/min":>10}{"s/run":>8}'
          f'{"yardsticks/run":>16}{"load":>7}')
    for workers, wall, rate, load in rows:
        per_run = wall / args.runs * workers  # worker-seconds per run
        print(f'{f"{workers} worker(s)":36}{wall:>8.1f}{rate:>10.1f}{wall / args.runs:>8.2f}{per_run / yard:>16.1f}'
              f'{load:>7.1f}')
    ratios = [rows[i + 1][2] / rows[i][2] for i in range(0, len(rows), 2)]
    print(f'speed-up 2 workers / 1 worker per pair: {", ".join(f"{r:.2f}x" for r in ratios)}; median '
          f'{float(np.median(ratios)):.2f}x (target >= 1.7x on 2 free cores)')
    load1 = os.getloadavg()
    print(f'yardstick at end {y1:.3f} s; load average at end: {load1[0]:.1f} {load1[1]:.1f} {load1[2]:.1f}')


if __name__ == '__main__':
    main()
