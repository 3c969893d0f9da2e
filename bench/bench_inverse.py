"""Benchmark of the controller (issue 3): controller step, REST->OPEN wall time, QP backends.

Run: ``./run.sh bench`` or ``python bench/bench_inverse.py``. Prints: controller step
(linearisation + QP) median and p99; wall time of REST->OPEN at h = 1 ms (500 steps, library
loop: controller + simulator, REST already computed); and, on the QPs recorded from that run,
each backend's accuracy against scipy's BVLS and its time.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from bench_qp import benchmark_solvers, print_table

from jaw_inverse.settings import ControllerConfig
from jaw_tasks.core.loop import Run, RunConfig, run_task
from jaw_tasks.core.tasks import make_task


def main() -> None:
    """Print the tables."""
    task = make_task('rest_to_open')
    Run(task, RunConfig())  # compile and warm caches
    walls, steps, problems = [], [], []
    for repeat in range(5):
        run = Run(task, RunConfig())
        t0 = time.perf_counter()
        for _ in range(task.n_steps(1e-3)):
            _, control = run.step()
            steps.append(control.compute_time_s)
            if repeat == 0:
                problems.append(control.problem)
        walls.append(time.perf_counter() - t0)
    steps_us = 1e6 * np.array(steps)
    print(f'{"controller (paper preset, daqp)":44}{"median":>10}{"p99":>10}')
    label = 'controller step: linearise + QP (µs)'
    print(f'{label:44}{np.median(steps_us):>10.1f}{np.percentile(steps_us, 99):>10.1f}')
    print(f'{"REST->OPEN, 500 steps, library loop (s)":44}{np.median(walls):>10.3f}{max(walls):>10.3f}')
    print()
    print('QP backends on the 500 recorded REST->OPEN problems (x vs scipy BVLS):')
    print_table(benchmark_solvers(problems))
    print()
    print('REST->OPEN per backend (failure_policy hold_previous, so a failed solve holds and is counted):')
    print(f'{"solver":14}{"wall s":>8}{"held steps":>12}{"mean |incisor error| x/y/z (mm)":>36}')
    for solver in ('daqp', 'osqp_refined', 'osqp'):
        config = RunConfig(controller=ControllerConfig(solver=solver, failure_policy='hold_previous'))
        t0 = time.perf_counter()
        series = run_task(task, config)
        wall = time.perf_counter() - t0
        error = 1e3 * np.abs(series['incisor_m'] - series['target_incisor_m']).mean(axis=0)
        print(f'{solver:14}{wall:>8.3f}{int(series["held"].sum()):>12}{" / ".join(f"{e:.3f}" for e in error):>36}')

if __name__ == '__main__':
    main()
