"""Issue 14's graph targets: lock-step step time over a minimal rclpy pair, and late steps in real time.

Run from the checkout (DDS stays in shared memory, in a ROS domain of this run's own)::

    python bench/bench_graph_targets.py [--rounds 3] [--pair-steps 2000] [--realtime-runs 5] [--realtime-s 5]

**Target 2** (graph lock-step, recording everything, markers at 30 Hz: step time at most 6x a
minimal rclpy lock-step pair in one process and 3x across processes, issue 23). Each round runs the yardstick
(:mod:`jaw_tasks.ros.lockstep_pair`: two nodes exchanging a ``/jaw/state``-sized and a
``/jaw/activations``-sized message per step on the graph's executor, nothing else) and the graph
(REST->OPEN, h = 1 ms, 500 steps, ``jaw-lab run`` defaults), each in one process and with one
process per node (both placed as ``jaw-lab run --processes`` places them), the pair just before and
just after the graph. Prints per round and the medians: µs per step of each, the ratio of the
graph's to the mean of the pair's two (target <= 6, <= 3) and the graph's steps/s (old targets >= 2,000
and >= 1,000). Step times are from the first step to the last (start-up excluded).

**Target 3** (real time at h = 1 ms: at most 1 % late steps in one process, 2 % with one process per
node; 5 s real-time runs, median of 5). Runs REST->OPEN for ``--realtime-s`` of sim = wall time,
alternating one process and one process per node, ``--realtime-runs`` times each. Before each pair
of runs, ``bench_machine.py``'s phase: the library loop on CPU 0 with CPU 1 idle and busy (a busy
CPU 1 slows a fast phase, not a slow one), and the load average.
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from jaw_tasks.ros.domain import claim_domain
from jaw_tasks.ros.env import apply_loopback_defaults

apply_loopback_defaults()
claim_domain()  # never beside another graph in one domain (see jaw_tasks.ros.domain)

import numpy as np  # noqa: E402
from bench_graph import TASK, graph_steps_per_s, library_steps_per_s  # noqa: E402
from bench_machine import machine_phase  # noqa: E402

from jaw_tasks.core.loop import RunConfig  # noqa: E402
from jaw_tasks.ros.graph import run_graph  # noqa: E402
from jaw_tasks.ros.lockstep_pair import run_pair  # noqa: E402

#: Graph step time over the pair's (issue 23: <= 6x in one process, <= 3x per node); late steps (%) in
#: real time; issue 14's old steps/s targets.
RATIO_TARGET = {False: 6.0, True: 3.0}
LATE_TARGET_PERCENT = {False: 1.0, True: 2.0}
RATE_TARGET = {False: 2000.0, True: 1000.0}
MODES = {False: 'one process', True: 'one process per node'}


def load() -> str:
    """The 1-minute load average of the machine."""
    return f'{os.getloadavg()[0]:.1f}'


def realtime_run(duration_s: float, processes: bool) -> tuple[int, int, float]:
    """Real time at h = 1 ms, markers 30 Hz: late steps, steps taken, and the largest mean |incisor error| (mm).

    The steps are the simulator's (all of the task's); the error is over the rows of the series
    rebuilt from the bag (those with every message: a wall-paced target stream need not have a
    sample at every step's stamp).
    """
    config = RunConfig()
    with tempfile.TemporaryDirectory() as tmp:
        run = run_graph(TASK, config, Path(tmp), realtime=True, processes=processes,
                        task_options={'duration_s': duration_s}, timeout_s=600)
        if run.exit_status != 0 or run.series is None:
            raise SystemExit(f'real-time graph run failed ({MODES[processes]}): {run.errors}')
        error_mm = 1e3 * np.abs(run.series['incisor_m'] - run.series['target_incisor_m']).mean(axis=0)
        return run.late_steps, round(duration_s / config.h_s), float(error_mm.max())


def lock_step(rounds: int, pair_steps: int) -> None:
    """Target 2: per round the pair and the graph in both modes; then the medians."""
    print(f'target 2: graph lock-step (REST->OPEN, 500 steps, recording, markers 30 Hz) over the lock-step pair '
          f'({pair_steps} steps), µs per step\n')
    print(f'{"round":>5s} {"mode":22s} {"pair us: before, after":>13s} {"graph us":>8s} {"ratio":>6s} '
          f'{"graph steps/s":>13s} {"library steps/s":>15s} {"load":>5s}')
    ratios: dict[bool, list[tuple[float, float, float]]] = {False: [], True: []}
    for round_number in range(1, rounds + 1):
        library = library_steps_per_s(0.5)
        for processes in (False, True):
            before_us = run_pair(pair_steps, processes=processes).step_time_s * 1e6
            rate, _, _ = graph_steps_per_s(0.5, processes=processes, marker_rate_hz=30.0)
            after_us = run_pair(pair_steps, processes=processes).step_time_s * 1e6
            pair_us, graph_us = (before_us + after_us) / 2, 1e6 / rate
            ratios[processes].append((pair_us, graph_us, graph_us / pair_us))
            print(f'{round_number:5d} {MODES[processes]:22s} {before_us:6.1f} {after_us:6.1f} {graph_us:8.0f} '
                  f'{graph_us / pair_us:6.1f} {rate:13.0f} {library:15.0f} {load():>5s}', flush=True)
    print()
    for processes, rows in ratios.items():
        pair_us, graph_us, ratio = (statistics.median(r[i] for r in rows) for i in range(3))
        verdict = 'met' if ratio <= RATIO_TARGET[processes] else 'NOT met'
        rate_verdict = 'met' if 1e6 / graph_us >= RATE_TARGET[processes] else 'NOT met'
        print(f'median, {MODES[processes]:22s}: pair {pair_us:.1f} us, graph {graph_us:.0f} us, ratio {ratio:.1f} '
              f'(target <= {RATIO_TARGET[processes]:g}: {verdict}); graph {1e6 / graph_us:.0f} steps/s '
              f'(old target >= {RATE_TARGET[processes]:.0f}: {rate_verdict})')


def real_time(runs: int, duration_s: float) -> None:
    """Target 3: late steps in real time, both modes alternating, each beside the machine's phase."""
    print(f'\ntarget 3: real time at h = 1 ms, REST->OPEN for {duration_s:g} s, markers 30 Hz, recording\n')
    print(f'{"run":>3s} {"mode":22s} {"late":>5s} {"steps":>6s} {"late %":>7s} {"err mm":>7s}   '
          f'{"phase: idle / busy steps/s":26s} {"load":>5s}')
    late: dict[bool, list[float]] = {False: [], True: []}
    for i in range(1, runs + 1):
        idle, busy, phase = machine_phase(runs=1)
        for processes in (False, True):
            n_late, steps, error_mm = realtime_run(duration_s, processes)
            late[processes].append(100.0 * n_late / steps)
            print(f'{i:3d} {MODES[processes]:22s} {n_late:5d} {steps:6d} {late[processes][-1]:7.2f} {error_mm:7.3f}   '
                  f'{phase:5s} {idle:6.0f} / {busy:6.0f} ({busy / idle:4.2f})   {load():>5s}', flush=True)
    print()
    for processes, percents in late.items():
        median = statistics.median(percents)
        verdict = 'met' if median <= LATE_TARGET_PERCENT[processes] else 'NOT met'
        print(f'median late steps, {MODES[processes]:22s}: {median:.2f} % (range {min(percents):.2f}-'
              f'{max(percents):.2f}; target <= {LATE_TARGET_PERCENT[processes]:g} %: {verdict})')


def main() -> None:
    """Print both tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--rounds', type=int, default=3, help='lock-step rounds (each: pair and graph, both modes)')
    parser.add_argument('--pair-steps', type=int, default=2000, help='round trips of the lock-step pair per run')
    parser.add_argument('--realtime-runs', type=int, default=5, help='real-time runs per mode (0: skip)')
    parser.add_argument('--realtime-s', type=float, default=5.0, help='wall (= sim) time of a real-time run, s')
    args = parser.parse_args()
    print(f'ROS_DOMAIN_ID {os.environ["ROS_DOMAIN_ID"]}, load average {load()} on {os.cpu_count()} CPUs')
    library_steps_per_s(0.05)  # compile / warm the caches
    graph_steps_per_s(0.05, processes=False, marker_rate_hz=0.0)
    run_pair(200)
    lock_step(args.rounds, args.pair_steps)
    if args.realtime_runs > 0:
        real_time(args.realtime_runs, args.realtime_s)


if __name__ == '__main__':
    main()
