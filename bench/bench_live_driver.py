"""The live-driver case, repeated: how the real-time graph tracks a 100 Hz driver, per mode.

Run from the checkout (the graph keeps DDS in shared memory itself)::

    python bench/bench_live_driver.py [--rounds 5] [--modes one_process processes]

Each round runs the case of ``tests/support/live_cases.py`` (a driver process at 100 Hz, +-2 ms
jitter, 5 % dropped frames, 20 ms latency; h = 10 ms, 1.5 s of sim time) once per mode, back to
back. One line per run: late steps, samples relayed, the incisor error against the recorded stream
after 0.1 s (mean and max), the median age of the newest sample when answered, and any error the
graph reported (a bag lacking samples the controller used is one); with the 1-minute load average.
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from jaw_tasks.ros.env import apply_loopback_defaults

apply_loopback_defaults()

import numpy as np  # noqa: E402

from tests.support.live_cases import run_live_driver_case  # noqa: E402

MODES = {'one_process': False, 'processes': True}


def main() -> None:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--rounds', type=int, default=3)
    parser.add_argument('--modes', nargs='+', choices=list(MODES), default=list(MODES))
    args = parser.parse_args()
    print(f"{'round':>5} {'mode':<12} {'late':>5} {'sent':>5} {'mean mm':>8} {'max mm':>7} {'age ms':>7} "
          f"{'load':>5}  error")
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.rounds):
            for mode in args.modes:
                run = run_live_driver_case(Path(tmp) / f'{r}-{mode}', MODES[mode])
                error = (run.tracking.error_m[run.tracking.t_s > 0.1] if run.tracking is not None
                         else np.array([np.nan]))
                age = np.median(run.sample_age_s) if run.sample_age_s else np.nan
                print(f'{r:>5} {mode:<12} {run.late_steps:>5} {run.sent:>5} {1e3 * error.mean():>8.3f} '
                      f'{1e3 * error.max():>7.3f} {1e3 * age:>7.1f} {os.getloadavg()[0]:>5.1f}  '
                      f'{"; ".join(run.errors)[:200]}', flush=True)


if __name__ == '__main__':
    main()
