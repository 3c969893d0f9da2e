"""Benchmark the analysis commands: ``jaw-lab report``, ``replay --open-loop`` and ``experiments``.

Run with the ROS environment set (``source shared/ros_env.sh``)::

    python bench/bench_report.py [--repeats 3] [--skip-experiments]

Records a 500-step OPEN->CLOSE bag through the ROS graph (markers at 30 Hz, as ``jaw-lab run``
records), then times each command in a fresh process (``python -m jaw_tasks.app.cli ...``, so imports
count, as for a user) and prints one row per command: median and worst wall time of ``--repeats``
runs, and the budget of issue 5 (report < 5 s, experiments < 2 min). Nothing here is a test: the
machine is shared and noisy.
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import NamedTuple

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from jaw_tasks.ros.env import apply_loopback_defaults  # noqa: E402

apply_loopback_defaults()

from jaw_tasks.core.loop import RunConfig  # noqa: E402
from jaw_tasks.ros.graph import run_graph  # noqa: E402

STEPS = 500
BUDGET_S = {'report': 5.0, 'experiments': 120.0}


class Row(NamedTuple):
    command: str
    median_s: float
    worst_s: float
    budget_s: float | None


def _timed(args: list[str], repeats: int) -> list[float]:
    """Wall times of ``python -m jaw_tasks.app.cli ARGS`` (fresh process each); exits on failure."""
    env = {**os.environ, 'PYTHONPATH': f'{ROOT}{os.pathsep}{os.environ.get("PYTHONPATH", "")}'}
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        done = subprocess.run([sys.executable, '-m', 'jaw_tasks.app.cli', *args], env=env,
                              capture_output=True, text=True)
        times.append(time.perf_counter() - start)
        if done.returncode != 0:
            sys.exit(f'jaw-lab {" ".join(args)} failed ({done.returncode}):\n{done.stdout}\n{done.stderr}')
    return times


def main() -> None:
    """Run the benchmark and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--skip-experiments', action='store_true', help='leave out the 2-minute experiments run')
    opts = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        run = run_graph('open_to_close', RunConfig(), work / 'open_to_close', timeout_s=300)
        if run.exit_status != 0 or run.steps != STEPS:
            sys.exit(f'graph run failed: {run.errors} ({run.steps} steps)')
        bag = str(run.bag_path)
        size_MB = sum(f.stat().st_size for f in run.bag_path.iterdir()) / 1e6
        times = _timed(['report', bag, '--out', str(work / 'report'), '--overwrite'], opts.repeats)
        rows.append(Row(f'report, 1 bag of {STEPS} steps ({size_MB:.1f} MB)', statistics.median(times), max(times),
                        BUDGET_S['report']))
        times = _timed(['replay', bag, '--open-loop'], opts.repeats)
        rows.append(Row(f'replay --open-loop, {STEPS} steps', statistics.median(times), max(times), None))
        if not opts.skip_experiments:
            times = _timed(['experiments', '--out', str(work / 'experiments')], 1)
            rows.append(Row('experiments (8 graph runs, 3 capacity searches, report)', times[0], times[0],
                            BUDGET_S['experiments']))
    print(f'{"command":58} {"median s":>9} {"worst s":>8} {"budget s":>9}')
    for row in rows:
        budget = '' if row.budget_s is None else f'{row.budget_s:.0f}'
        print(f'{row.command:58} {row.median_s:9.2f} {row.worst_s:8.2f} {budget:>9}')


if __name__ == '__main__':
    main()
