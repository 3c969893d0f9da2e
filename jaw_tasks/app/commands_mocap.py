"""``jaw-lab stream FILE`` (a tracking file drives the graph) and ``jaw-lab export BAG`` (a run as a tracking file).

``stream`` replays a C3D, TRC or CSV file or ArtiSynth probes (a ``.art`` definition of a jaw
position and an axis-angle orientation probe, or the position probe's data file with
``--orientation-probe`` and ``--point``) through the graph with ``mocap_source`` (lock-step by
default, ``--realtime`` on the wall clock), writes the bag in ``--out`` and prints the tracking
summary: steps, samples sent, dropouts, stream events, late steps, incisor error against the
stream (interpolated at each step). ``export`` writes a recorded run's jaw pose and landmarks
(incisor, condyles, molars) at ``--rate-hz`` as C3D, TRC or CSV.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from jaw_inverse.errors import InverseError
from jaw_sim.errors import JawSimError
from jaw_tasks.app.commands_run import add_overwrite, default_out_dir
from jaw_tasks.app.preflight import require_ros
from jaw_tasks.core.errors import TaskError
from jaw_tasks.core.output_paths import check_out_dir, check_out_file, output_folder, replaced_file

#: Body points a tracking file's pose positions may refer to (jaw_tasks.io.recording.POSE_POINTS).
POINTS = ('body_origin', 'lower_incisor', 'right_condyle', 'left_condyle')


def add_stream(sub: argparse._SubParsersAction) -> None:
    """Register ``stream``."""
    p = sub.add_parser('stream', help='drive the graph from a tracking file (C3D, TRC, CSV, ArtiSynth probes)',
                       description=__doc__.splitlines()[0])
    p.add_argument('file', type=Path, help='tracking file (.c3d, .trc, .csv; ArtiSynth probes .art, .txt, .raw)')
    p.add_argument('--out', type=Path, help='output folder (default: out/stream-<UTC date-time>); must not exist '
                   'or be empty')
    p.add_argument('--format', default='auto', choices=('auto', 'c3d', 'trc', 'csv', 'probe'),
                   help='file format (default: by suffix; .art, .probes, .txt, .raw are ArtiSynth probes)')
    p.add_argument('--length-unit', choices=('m', 'cm', 'mm'),
                   help='length unit, if the file does not declare it (ArtiSynth probes: default mm)')
    p.add_argument('--angle-unit', choices=('rad', 'deg'),
                   help='CSV rotation-vector unit, if undeclared; ArtiSynth axis-angle angles (default rad)')
    p.add_argument('--frame', help="frame of the positions, if the file does not say (default: 'skull')")
    p.add_argument('--point', choices=POINTS, help='CSV, probe data file: body point of the pose positions, if the '
                   'file does not say (overrides a probe definition\'s)')
    p.add_argument('--orientation-probe', type=Path, metavar='FILE',
                   help='ArtiSynth position probe data file: its axis-angle orientation probe (4 values per knot)')
    p.add_argument('--probe-rate-hz', type=float, metavar='HZ',
                   help='ArtiSynth probes: sample them at this rate (default: the knots of two linear probes '
                        'with the same knot times, else 100 Hz)')
    p.add_argument('--track-point', default='lower_incisor', choices=POINTS,
                   help='body point interpolated and tracked by the controller (default: lower_incisor)')
    p.add_argument('--rotation-weight-m', type=float, default=0.0, metavar='M',
                   help='rotation against translation in the tracked pose, m/rad: 1 rad of orientation error '
                        "counts like M metres (default 0: the controller preset's ratio, 1e-3 m/rad)")
    p.add_argument('--posture', default='REST', help='start posture of the simulated jaw (default: REST)')
    p.add_argument('--config', type=Path, help='YAML run configuration (h_s, model, controller)')
    p.add_argument('--h-s', type=float, help='time step, s')
    p.add_argument('--realtime', action='store_true', help='on the wall clock (default: lock-step on /clock)')
    p.add_argument('--measure-latency', action='store_true', help='with --realtime: the controller answers for the '
                   'step at which its activations will be applied, by the lag it measures (experimental; off)')
    p.add_argument('--monitor', default='stop', choices=('stop', 'hold', 'off'),
                   help='plausibility monitor on an implausible target or state: stop the run (default), hold '
                        'the last plausible target, or off')
    p.add_argument('--monitor-limit', action='append', default=[], metavar='NAME=VALUE',
                   help='a monitor limit other than its default, SI units (repeatable): max_rotation_rad=0.45, '
                        'max_condyle_shift_m=0.02, max_incisor_speed_m_s=1, max_angular_speed_rad_s=15, '
                        'max_tracking_error_m=0.01')
    p.add_argument('--processes', action='store_true', help='one process per node, as `ros2 run` would')
    p.add_argument('--no-pin-cpus', action='store_true', help='with --processes: leave the CPU placement of the '
                   'node processes to the scheduler (as `jaw-lab run --processes --no-pin-cpus`)')
    add_overwrite(p)
    p.set_defaults(func=stream_command)


def add_export(sub: argparse._SubParsersAction) -> None:
    """Register ``export``."""
    p = sub.add_parser('export', help="write a recorded run's jaw motion as a tracking file",
                       description=__doc__.splitlines()[0])
    p.add_argument('bag', type=Path, help='bag folder of a run')
    group = p.add_mutually_exclusive_group(required=True)
    for fmt in ('c3d', 'trc', 'csv'):
        group.add_argument(f'--{fmt}', type=Path, metavar='FILE', help=f'write a .{fmt} file')
    p.add_argument('--rate-hz', type=float, default=100.0, help='sample rate of the file, Hz (default 100)')
    p.add_argument('--length-unit', default='mm', choices=('m', 'cm', 'mm'), help='length unit of the file')
    p.add_argument('--overwrite', action='store_true', help='replace an existing file (default: refuse it)')
    p.set_defaults(func=export_command)


def stream_command(args: argparse.Namespace) -> int:
    """Execute ``jaw-lab stream``."""
    from jaw_tasks.app.commands_run import load_run_config  # noqa: PLC0415 - loaded when run
    from jaw_tasks.core.config_check import check_run_config  # noqa: PLC0415 - loaded when run

    out = args.out or default_out_dir('stream')
    config = load_run_config(args.config, args.h_s)
    require_ros(alternative='')
    check_out_dir(out, 'stream', overwrite=args.overwrite, inputs=(args.file,))
    check_run_config(config, str(args.config or 'stream'))
    from jaw_tasks.ros.stream_graph import run_stream_graph  # noqa: PLC0415 - rclpy only when needed

    options = {'format': args.format, 'length_unit': args.length_unit, 'angle_unit': args.angle_unit,
               'frame': args.frame, 'point': args.point, 'probe_rate_hz': args.probe_rate_hz,
               'orientation_probe': str(args.orientation_probe.resolve()) if args.orientation_probe else None}
    try:
        with output_folder(out, 'stream', overwrite=args.overwrite, inputs=(args.file,)) as folder:
            run = run_stream_graph(args.file, folder.path, config, realtime=args.realtime,
                                   initial_posture=args.posture, point=args.track_point, read_options=options,
                                   processes=args.processes, pin_cpus=not args.no_pin_cpus,
                                   measure_latency=args.measure_latency, monitor=args.monitor,
                                   monitor_limits=_named_values(args.monitor_limit, '--monitor-limit'),
                                   rotation_weight_m=args.rotation_weight_m)
            if not run.errors:
                folder.commit()
    except (TaskError, JawSimError, InverseError) as err:
        print(f'error: {err}', file=sys.stderr)
        return 2
    print(f'bag: {folder.relocated(run.bag_path)}')
    print(f'steps {run.steps}, late {run.late_steps}; samples {run.samples}: sent {run.sent}, dropouts {run.dropouts}; '
          f'stream events {run.stream_events}')
    print(f'answers latency-compensated (for a later step than their state): {run.compensated_steps}')
    if run.tracking is not None:
        e = run.tracking.error_m * 1e3
        print(f'incisor error against the stream: mean {e.mean():.4f} mm, max {e.max():.4f} mm')
    if run.sample_age_s:
        ages = sorted(run.sample_age_s)
        print(f'newest sample when answered: {1e3 * ages[len(ages) // 2]:+.1f} ms '
              f'(median; negative = ahead of the step)')
    for error in run.errors:
        print(f'error: {error}', file=sys.stderr)
    return 1 if run.errors else 0


def _named_values(items: list[str], option: str) -> dict[str, float]:
    """``NAME=VALUE`` strings as numbers by name; TaskError naming ``option`` for one that is not."""
    values = {}
    for item in items:
        name, _, text = item.partition('=')
        try:
            values[name.strip()] = float(text)  # no '=': text is '', not a number
        except ValueError:
            raise TaskError(f'{option} {item!r}: expected NAME=VALUE with a number, e.g. '
                            f'max_condyle_shift_m=0.025') from None
    return values


def export_command(args: argparse.Namespace) -> int:
    """Execute ``jaw-lab export``."""
    import numpy as np  # noqa: PLC0415 - loaded when run

    from jaw_sim.model import build_model  # noqa: PLC0415 - loaded when run
    from jaw_tasks.bag.reader import check_bag_path, read_bag  # noqa: PLC0415 - loaded when run
    from jaw_tasks.io.export import recording_from_poses  # noqa: PLC0415 - loaded when run
    from jaw_tasks.io.formats import write_tracking  # noqa: PLC0415 - loaded when run
    from jaw_tasks.wire.messages import STATE, quaternion_xyzw, state_from_cdr  # noqa: PLC0415 - loaded when run

    path = args.c3d or args.trc or args.csv
    fmt = 'c3d' if args.c3d else 'trc' if args.trc else 'csv'
    check_bag_path(args.bag)
    check_out_file(path, overwrite=args.overwrite, inputs=(args.bag,), option=f'--{fmt}')
    try:
        model = build_model()
        states = sorted((state_from_cdr(r.data, model.com_body_m) for r in read_bag(args.bag).records.get(STATE, ())),
                        key=lambda s: s[0])
        if len(states) < 2:
            raise TaskError(f'{args.bag}: {len(states)} message(s) on {STATE}; a run needs at least 2')
        t = np.array([t_ns * 1e-9 for t_ns, _ in states])
        q = np.array([quaternion_xyzw(s.R) for _, s in states])
        p = np.array([s.body_origin_m(model.com_body_m) for _, s in states])
        recording = recording_from_poses(t, q, p, model, args.rate_hz, source=args.bag.name)
        with replaced_file(path) as partial:
            write_tracking(recording, partial, fmt, length_unit=args.length_unit)
    except (TaskError, JawSimError) as err:
        print(f'error: {err}', file=sys.stderr)
        return 2
    print(f'{path}: {recording.n} samples at {args.rate_hz:g} Hz ({", ".join(recording.marker_names)}; '
          f'{"pose + markers" if fmt == "csv" else "markers"})')
    return 0
