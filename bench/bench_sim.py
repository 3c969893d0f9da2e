"""Benchmark of the forward step and its linearisation (issue 2): prints a table, µs per call.

Run: ``./run.sh bench`` or ``python bench/bench_sim.py``. Measured on a state in the middle of a
REST->OPEN movement; medians and 99th percentiles over many calls.
"""
from __future__ import annotations

import time

import numpy as np

from jaw_sim.kernels import integrate, linear_response, prepare_step
from jaw_sim.model import build_model
from jaw_sim.simulator import Simulator
from jaw_tasks.core.loop import Run, RunConfig
from jaw_tasks.core.tasks import make_task

N = 5000


def timed(fun, n: int = N) -> tuple[float, float]:
    """Median and 99th percentile of ``fun()`` in µs."""
    for _ in range(50):
        fun()
    samples = np.empty(n)
    for i in range(n):
        t0 = time.perf_counter()
        fun()
        samples[i] = time.perf_counter() - t0
    return 1e6 * float(np.median(samples)), 1e6 * float(np.percentile(samples, 99))


def main() -> None:
    """Print the table."""
    run = Run(make_task('rest_to_open'), RunConfig())
    for _ in range(250):
        run.step()
    state, a = run.simulator.state, run.controller.previous_activations
    sim = Simulator(build_model(), 1e-3, state)
    ev = sim.evaluator
    args = (state.R, state.com_m, state.v_m_s, state.omega_rad_s, 1e-3, sim.model.mass_kg, *ev._static)
    e = sim.evaluate()
    active = np.ones(2, dtype=bool)

    def step_and_linearize() -> None:
        sim.reset(state)
        sim.linearize()
        sim.step(a)

    def step_only() -> None:
        sim.reset(state)
        sim.step(a)

    rows = [
        ('forces + Jacobians + constraint rows (kernel)', timed(lambda: prepare_step(*args))),
        ('evaluation incl. unpacking', timed(lambda: ev.evaluate(state, 1e-3))),
        ('KKT solve, 14 right-hand sides (kernel)',
         timed(lambda: linear_response(e.M_hat, e.G, e.rhs_free, e.g, e.A, 1e-3, active))),
        ('integration on SE(3) (kernel)', timed(lambda: integrate(state.R, state.com_m, state.twist, 1e-3))),
        ('Simulator.step', timed(step_only)),
        ('Simulator.step + linearize', timed(step_and_linearize)),
    ]
    print(f'{"jaw_sim (h = 1 ms, hemi model, 14 lines, 2 constraints)":56}{"median µs":>11}{"p99 µs":>9}')
    for name, (median, p99) in rows:
        print(f'{name:56}{median:>11.1f}{p99:>9.1f}')
    median = rows[-1][1][0]
    print(f'{"=> steps/s with linearisation (1 / median)":56}{1e6 / median:>11.0f}')


if __name__ == '__main__':
    main()
