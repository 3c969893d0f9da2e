"""How much work on the other CPU slows the library loop: do this machine's CPUs share a core?

Run from the checkout::

    python bench/bench_machine.py [--repeats 3]

Pins this process to CPU 0 and times the library loop (controller + simulator, REST->OPEN at
h = 1 ms, no ROS; median of 5 runs) with the other CPU idle, then with a busy loop of the lowest
priority (``SCHED_IDLE``) pinned to it, alternating ``--repeats`` times. On separate cores the two
rates agree; on SMT siblings, or vCPUs that share a host core's budget, the loaded rate is lower.
The graph benchmarks (``bench_graph.py``) are only comparable between runs whose idle rates agree;
``bench_graph_targets.py`` prints :func:`machine_phase` beside its real-time runs.
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_graph import library_steps_per_s

#: A busy loop that runs only when nothing else wants its CPU.
SPINNER = 'import os\nos.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))\nwhile True:\n    pass\n'


def library_rate(runs: int = 5) -> float:
    """Median steps/s of ``runs`` library loops (0.5 s of sim time each)."""
    return statistics.median(library_steps_per_s(0.5) for _ in range(runs))


#: Busy/idle ratio below which CPU 0's core is taken to be ours alone (fast phase); measured 0.57-0.64 then,
#: 0.95-1.05 in slow phases (docs/performance.md, 2026-12-14).
OWN_CORE_RATIO = 0.85


def machine_phase(runs: int = 3) -> tuple[float, float, str]:
    """Library-loop steps/s on the first CPU with the second idle, then busy, and the phase they show.

    This process is pinned to the first CPU while measuring and then gets its CPUs back. The phase is
    ``'fast'`` when the busy CPU slows the loop (the core under the first CPU is otherwise ours),
    ``'slow'`` when it does not (something else shares that core already).
    """
    cpus = os.sched_getaffinity(0)
    if len(cpus) < 2:
        raise SystemExit(f'needs two CPUs; this process may use {sorted(cpus)}')
    own, other = sorted(cpus)[:2]
    os.sched_setaffinity(0, {own})
    try:
        idle = library_rate(runs)
        spinner = subprocess.Popen([sys.executable, '-c', SPINNER])
        try:
            os.sched_setaffinity(spinner.pid, {other})
            loaded = library_rate(runs)
        finally:
            spinner.kill()
            spinner.wait()
    finally:
        os.sched_setaffinity(0, cpus)
    return idle, loaded, 'fast' if loaded / idle < OWN_CORE_RATIO else 'slow'


def main() -> None:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeats', type=int, default=3)
    args = parser.parse_args()
    library_steps_per_s(0.05)  # compile / warm the caches
    own, other = sorted(os.sched_getaffinity(0))[:2]
    print(f'library loop on CPU {own}, steps/s{"":14s} {"idle":>8s} {"loaded":>8s} {"ratio":>6s} {"phase":>6s}')
    for i in range(args.repeats):
        idle, loaded, phase = machine_phase(runs=5)
        print(f'{f"round {i + 1} (CPU {other} idle / busy)":38s} {idle:8.0f} {loaded:8.0f} {loaded / idle:6.2f} '
              f'{phase:>6s}')


if __name__ == '__main__':
    main()
