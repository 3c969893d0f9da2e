"""Real-time measured latency compensation: a 67 Hz tracker stream through the real-time graph, with and without.

Run from the checkout (the graph keeps DDS in shared memory itself)::

    python bench/bench_stream_latency.py [--rounds 2] [--duration 2] [--h-ms 1 5] [--chase-ms 0] [--processes]

The stream is the measured-recording look-alike of ``tests/support/mocap_streams.py`` (67 Hz, irregular
14-15 ms intervals, quantised to 0.01 mm / 0.01 rad, REST -> OPEN -> REST over the stream),
written as a pose CSV and replayed by ``jaw-lab stream --realtime`` (``run_stream_graph``). Each
round runs every configuration once, with and without ``measure_latency`` back to back, so the pair sees the same
load. One line per run: late steps (the simulator held the previous activations), answers the
controller gave for a later step (``latency.compensated_steps``), the incisor error against the
stream (interpolated at each step; mean and max), the median age of the newest sample when
answered, whether the plausibility monitor stopped the run; with the 1-minute load average and the
library loop's steps/s of the round (the yardstick: this shared machine's speed drifts 2x).
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from jaw_tasks.ros.env import apply_loopback_defaults

apply_loopback_defaults()

import numpy as np  # noqa: E402
from bench_graph import library_steps_per_s  # noqa: E402

from jaw_inverse.settings import ControllerConfig  # noqa: E402
from jaw_tasks.core.loop import RunConfig  # noqa: E402
from jaw_tasks.io.formats import write_tracking  # noqa: E402
from jaw_tasks.io.recording import TrackingRecording  # noqa: E402
from jaw_tasks.ros.stream_graph import run_stream_graph  # noqa: E402
from tests.support.mocap_streams import tracker_samples  # noqa: E402


def write_stream(path: Path, duration_s: float) -> None:
    """The quantised 67 Hz stream, REST -> OPEN -> REST in ``duration_s``, as a pose CSV (body origin, skull)."""
    samples = tracker_samples(duration_s, period_s=duration_s)
    write_tracking(TrackingRecording(np.array([t for t, _, _ in samples]), R=np.array([R for _, R, _ in samples]),
                                     p_m=np.array([p for _, _, p in samples]), point='body_origin',
                                     source='mocap67'), path)


def main() -> None:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--rounds', type=int, default=2)
    parser.add_argument('--duration', type=float, default=2.0, help='stream length, s')
    parser.add_argument('--h-ms', type=float, nargs='+', default=[1.0, 5.0])
    parser.add_argument('--chase-ms', type=float, default=0.0, help='controller chase time, ms (0: the paper)')
    parser.add_argument('--processes', action='store_true', help='one process per node')
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / 'mocap67.csv'
        write_stream(path, args.duration)
        print(f'67 Hz stream, {args.duration:g} s, chase {args.chase_ms:g} ms, '
              f'{"processes" if args.processes else "one process"}')
        print(f'{"round":>5} {"h ms":>5} {"comp":>5} {"late":>11} {"ahead":>6} {"err mean mm":>11} {"max mm":>7} '
              f'{"age ms":>7} {"load":>5} {"lib st/s":>8}  outcome')
        for r in range(args.rounds):
            lib = library_steps_per_s(0.3)
            for h_ms in args.h_ms:
                config = RunConfig(h_s=h_ms * 1e-3, controller=ControllerConfig(chase_time_s=args.chase_ms * 1e-3))
                for comp in (False, True):
                    run = run_stream_graph(path, Path(tmp) / f'r{r}-h{h_ms}-{comp}', config, realtime=True,
                                           measure_latency=comp, processes=args.processes, timeout_s=600)
                    e = run.tracking.error_m * 1e3 if run.tracking is not None else np.array([np.nan])
                    age = 1e3 * statistics.median(run.sample_age_s) if run.sample_age_s else float('nan')
                    outcome = 'ok' if not run.errors else run.errors[0][:90]
                    print(f'{r:>5} {h_ms:>5g} {"yes" if comp else "no":>5} {f"{run.late_steps}/{run.steps}":>11} '
                          f'{run.compensated_steps:>6} {e.mean():>11.4f} {e.max():>7.3f} {age:>7.1f} '
                          f'{os.getloadavg()[0]:>5.1f} {lib:>8.0f}  {outcome}', flush=True)


if __name__ == '__main__':
    main()
