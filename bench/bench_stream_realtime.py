"""Issue 23's real-time targets: a recording streamed in real time at h = 1 ms, one process and per node.

Run from the checkout (DDS stays in shared memory, in a ROS domain of this run's own)::

    python bench/bench_stream_realtime.py [FILE] [--rounds 1] [-- EXTRA jaw-lab stream ARGUMENTS]

Each round streams ``FILE`` with ``jaw-lab stream FILE --realtime --h-s 0.001 EXTRA`` (the
controller's defaults: the stream read one measured sample interval in the past, a late sample's
correction blended over 20 ms, the chase time the stream's interval), in one process and with
``--processes``, each as a command of its own, and reads its ``summary.json``: steps, late steps
(%), the controller's answer rate (answered / states sent), incisor error against the stream as
tracked (mean / max), whether the plausibility monitor (or anything else) stopped the run, and when.
Beside it, measured in the same run just before each round: the yardstick of the graph benchmarks,
the bare rclpy lock-step pair (:mod:`jaw_tasks.ros.lockstep_pair`, µs per round trip, one process
and across processes), and the load average.

``FILE`` defaults to a recording that streams today: REST->OPEN run in the library and exported
(``jaw_tasks.io.export``) as a 67 Hz CSV, the rate of the sydney recording (in a temporary
folder). The sydney recording must be read as a displacement of the right condyle (a reading
option of ``jaw-lab stream`` being added); pass its reading options after ``--``, e.g.
``python bench/bench_stream_realtime.py jaw_sim/data/reference/sydney/poseProbe.art -- --posture IP``.

Targets (issue 23, quiet machine): late steps <= 1 % (one process), <= 2 % (per node); answer rate
>= 98 % per node; incisor error <= 0.5 mm mean; no monitor stop.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from jaw_tasks.ros.domain import claim_domain
from jaw_tasks.ros.env import apply_loopback_defaults

apply_loopback_defaults()
claim_domain()  # never beside another graph in one domain (see jaw_tasks.ros.domain)

ROOT = Path(__file__).resolve().parents[1]
COMMAND = 'import sys; from jaw_tasks.app.cli import main; raise SystemExit(main(sys.argv[1:]))'
MODES = {False: 'one process', True: 'per node'}
#: The default recording's rate, Hz (the sydney recording's).
RATE_HZ = 67.0


def default_recording(folder: Path) -> Path:
    """REST->OPEN from the library loop as a 67 Hz CSV."""
    from jaw_sim.model import build_model
    from jaw_tasks.core.loop import RunConfig, run_task
    from jaw_tasks.core.tasks import make_task
    from jaw_tasks.io.export import recording_from_series
    from jaw_tasks.io.formats import write_tracking

    model = build_model()
    series = run_task(make_task('rest_to_open', model.config), RunConfig())
    path = folder / 'rest_to_open_67hz.csv'
    write_tracking(recording_from_series(series, model, RATE_HZ, source='rest_to_open'), path)
    return path


def stream_once(path: Path, out: Path, processes: bool, extra: list[str]) -> dict[str, object]:
    """One ``jaw-lab stream --realtime`` run; its summary.json and exit status."""
    args = ['stream', str(path), '--realtime', '--h-s', '0.001', '--out', str(out),
            *(['--processes'] if processes else []), *extra]
    done = subprocess.run([sys.executable, '-c', COMMAND, *args], cwd=ROOT, capture_output=True, text=True,
                          env={**os.environ, 'PYTHONPATH': str(ROOT)}, timeout=600)
    summary_file = out / 'summary.json'
    if not summary_file.exists():
        raise SystemExit(f'jaw-lab stream exited {done.returncode} without summary.json: {done.stderr[-2000:]}')
    return {**json.loads(summary_file.read_text()), 'exit': done.returncode}


def row(mode: str, s: dict[str, object]) -> str:
    """A table row of one run's summary."""
    steps = int(s.get('steps') or 0)
    late = 100 * int(s.get('late_steps') or 0) / steps if steps else float('nan')
    rate = s.get('answer_rate')
    mean = s.get('incisor_error_mean_m')
    peak = s.get('incisor_error_max_m')
    error = f'{1e3 * float(mean):.3f} / {1e3 * float(peak):.3f}' if mean is not None else '-'
    stopped = (f'yes, t = {float(s["stopped_at_s"]):.3f} s ({s.get("ending")})' if s.get('stopped_at_s') is not None
               else 'no')
    answer = f'{100 * float(rate):.1f}' if rate is not None else '-'
    return f'| {mode} | {steps} | {late:.2f} | {answer} | {error} | {stopped} | {s["exit"]} |'


def main() -> None:
    """Run the rounds and print the table (see the module doc)."""
    from jaw_tasks.ros.lockstep_pair import run_pair

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('file', nargs='?', type=Path, help='tracking file (default: REST->OPEN as a 67 Hz CSV)')
    parser.add_argument('--rounds', type=int, default=1, help='runs per mode (default 1)')
    argv = sys.argv[1:]
    cut = argv.index('--') if '--' in argv else len(argv)  # after --: more jaw-lab stream arguments
    args, extra = parser.parse_args(argv[:cut]), argv[cut + 1:]
    with tempfile.TemporaryDirectory() as tmp:
        path = args.file.resolve() if args.file else default_recording(Path(tmp))
        print(f'recording: {path}; jaw-lab stream --realtime --h-s 0.001 {" ".join(extra)}')
        print('| mode | steps | late steps % | answer rate % | incisor error mean / max, mm | stopped | exit |')
        print('|---|---:|---:|---:|---|---|---:|')
        yardsticks = []
        for k in range(args.rounds):
            pair = {p: run_pair(2000, processes=p).step_time_s * 1e6 for p in MODES}
            yardsticks.append(f'round {k + 1}: bare rclpy lock-step pair {pair[False]:.0f} µs (one process), '
                              f'{pair[True]:.0f} µs (processes) per round trip; load {os.getloadavg()[0]:.1f}')
            for processes, mode in MODES.items():
                print(row(mode, stream_once(path, Path(tmp) / f'run{k}_{int(processes)}', processes, extra)),
                      flush=True)
        print('\nyardstick, measured before each round (h = 1000 µs):')
        for line in yardsticks:
            print(f'  {line}')


if __name__ == '__main__':
    main()
