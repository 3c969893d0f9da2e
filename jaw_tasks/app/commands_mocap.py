"""``jaw-lab stream FILE`` (a tracking file drives the graph) and ``jaw-lab export BAG`` (a run as a tracking file).

``stream`` replays a C3D, TRC or CSV file or ArtiSynth probes (a ``.art`` definition of a jaw
position and an axis-angle orientation probe, or the position probe's data file with
``--orientation-probe`` and ``--point``) through the graph with ``mocap_source`` (lock-step by
default, ``--realtime`` on the wall clock), writes the bag in ``--out`` and prints the tracking
summary: steps, samples sent, dropouts, stream events, late steps, the controller's answer rate,
incisor error against the stream (interpolated at each step, as delayed as the controller read
it), the registration of a marker file, and how the run ended; ``--out``/summary.json says the
same (``complete``, or ``incomplete`` with the reason: the controller or its monitor stopped it, a
node failed, interrupted). Exit 0 complete, 1 stopped or failed, 2 bad input, 130 interrupted
(Ctrl-C, SIGTERM). ``export`` writes a recorded run's jaw pose and landmarks (incisor, condyles,
molars) at ``--rate-hz`` as C3D (with the markers' body coordinates in ``JAW_LAB:BODY_POINTS``), CSV
(with the pose) or TRC (the body coordinates beside it, ``FILE.body.csv``), so each streams back.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from jaw_inverse.errors import InverseError
from jaw_sim.errors import JawSimError
from jaw_tasks.app.commands_run import add_overwrite, default_out_dir
from jaw_tasks.app.errors import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_INTERRUPTED
from jaw_tasks.app.foxglove_option import add_foxglove_option
from jaw_tasks.app.preflight import require_ros
from jaw_tasks.core.errors import TaskError
from jaw_tasks.core.output_paths import check_out_dir, check_out_file, output_folder, replaced_file
from jaw_tasks.core.outputs import INCOMPLETE
from jaw_tasks.io.recording import DEFAULT_MAX_GAP_S, DEFAULT_REFERENCE_POSTURE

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
    _add_registration_options(p)
    p.add_argument('--track-point', default='lower_incisor', choices=POINTS,
                   help='body point interpolated and tracked by the controller (default: lower_incisor)')
    p.add_argument('--rotation-weight-m', type=float, default=0.0, metavar='M',
                   help='rotation against translation in the tracked pose, m/rad: 1 rad of orientation error '
                        "counts like M metres (default 0: the controller preset's ratio, 1e-3 m/rad)")
    p.add_argument('--posture', default='REST', help='start posture of the simulated jaw (default: REST)')
    p.add_argument('--config', type=Path, help='YAML run configuration (h_s, model, controller)')
    p.add_argument('--h-s', type=float, help='time step, s')
    p.add_argument('--realtime', action='store_true', help='on the wall clock (default: lock-step on /clock)')
    p.add_argument('--delay-s', type=float, default=None, metavar='S',
                   help='track the stream this much in the past, s, so that its targets are interpolated '
                        '(default: with --realtime one sample interval, measured from the stream; lock-step 0)')
    p.add_argument('--blend-s', type=float, default=None, metavar='S',
                   help='with --realtime: blend the correction a late sample makes to an extrapolated target in '
                        'over this time, s (default 0.02; 0: at once)')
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
    add_foxglove_option(p)
    add_overwrite(p)
    p.set_defaults(func=stream_command)


def _add_registration_options(p: argparse.ArgumentParser) -> None:
    """``stream``'s options of how a file becomes jaw poses: registration, displacement reading, gaps."""
    g = p.add_argument_group('registration, displacement reading and gaps (mocap_source parameters, '
                             'docs/motion_capture.md)')
    g.add_argument('--tracker-to-skull', metavar='FILE_OR_VALUES',
                   help='the tracker frame in the skull frame, x_skull = R x_tracker + p, p in m: 7 values x,y,z,qx,'
                        'qy,qz,qw, 12 (3x4 [R|p]) or 16 (4x4) row by row, or a text/YAML file holding them '
                        '(default: identity)')
    g.add_argument('--static-trial-s', type=float, metavar='S',
                   help="markers: the file's first S seconds are a static trial in --reference-posture; it gives the "
                        "jaw markers' body coordinates (and, with --skull-marker-coordinates, the tracker-to-skull "
                        'transform)')
    g.add_argument('--marker-body-coordinates', type=Path, metavar='FILE',
                   help="markers: the jaw markers' body-frame coordinates, a CSV marker,x_mm,y_mm,z_mm (what "
                        '`jaw-lab export --trc` writes beside its file)')
    g.add_argument('--skull-marker-coordinates', type=Path, metavar='FILE',
                   help="with --static-trial-s: head markers' skull-frame coordinates (CSV as above); the static "
                        'trial fits the tracker-to-skull transform to them')
    g.add_argument('--reference-posture', default=DEFAULT_REFERENCE_POSTURE, metavar='POSTURE',
                   help='posture of the static trial and of zero displacement (default IP, where ArtiSynth\'s jaw '
                        'body frame is the skull frame)')
    g.add_argument('--displacement-of', choices=POINTS, metavar='POINT',
                   help='CSV, ArtiSynth probes: the positions are displacements of this body point from its place '
                        'in --reference-posture, the orientations the rotation about it (instead of --point); '
                        f'one of {", ".join(POINTS)}')
    g.add_argument('--max-gap-s', type=float, default=DEFAULT_MAX_GAP_S, metavar='S',
                   help='longest run of dropouts (time between two samples with a pose) bridged by interpolation, '
                        f's (default {DEFAULT_MAX_GAP_S:g}); a file with a longer gap is refused')


def _read_options(args: argparse.Namespace) -> dict[str, object]:
    """``stream``'s file options as :func:`jaw_tasks.ros.stream_graph.run_stream_graph` takes them (paths absolute)."""
    from jaw_sim.config import check_range  # noqa: PLC0415 - loaded when run
    from jaw_tasks.io.registration import read_transform, transform_values  # noqa: PLC0415 - loaded when run

    def absolute(path: Path | None) -> str | None:
        return str(path.resolve()) if path else None

    check_range('--max-gap-s', args.max_gap_s, 0.0, 3600.0, lo_open=True)
    if args.static_trial_s is not None:
        check_range('--static-trial-s', args.static_trial_s, 0.0, 3600.0, lo_open=True)

    return {'format': args.format, 'length_unit': args.length_unit, 'angle_unit': args.angle_unit,
            'frame': args.frame, 'point': args.point, 'probe_rate_hz': args.probe_rate_hz,
            'orientation_probe': absolute(args.orientation_probe),
            'tracker_to_skull': transform_values(read_transform(args.tracker_to_skull, '--tracker-to-skull'))
            if args.tracker_to_skull else None,
            'static_trial_s': args.static_trial_s, 'marker_body_coordinates': absolute(args.marker_body_coordinates),
            'skull_marker_coordinates': absolute(args.skull_marker_coordinates),
            'displacement_of': args.displacement_of, 'reference_posture': args.reference_posture,
            'max_gap_s': args.max_gap_s}


def _print_source_report(report: dict[str, Any]) -> None:
    """The registration and gaps ``mocap_source`` reported (nothing for a pose file without dropouts)."""
    import numpy as np  # noqa: PLC0415 - loaded when run

    if report.get('registration') not in (None, 'pose'):
        matrix = np.asarray(report['tracker_to_skull'], dtype=float).reshape(4, 4)
        print(f"registration ({report['registration']}): tracker to skull [R | p_m] = "
              f'{np.round(matrix[:3], 6).tolist()}; '
              f"jaw markers {report['cluster']}, RMS residual {1e3 * float(report['registration_residual_m']):.4f} mm "
              f"over {report['registration_frames']} frames")
    if report.get('gaps'):
        print(f"gaps bridged: {report['gaps']}, the longest {float(report['longest_gap_s']):.3f} s")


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
    from jaw_tasks.core.outputs import STARTED_REASON, write_status  # noqa: PLC0415 - loaded when run

    out = args.out or default_out_dir('stream')
    config = load_run_config(args.config, args.h_s)
    require_ros(alternative='')
    check_out_dir(out, 'stream', overwrite=args.overwrite, inputs=(args.file,))
    check_run_config(config, str(args.config or 'stream'))
    from jaw_tasks.ros.node_settings import MEASURED_DELAY, StreamSettings  # noqa: PLC0415 - rclpy only when needed
    from jaw_tasks.ros.stream_graph import run_stream_graph  # noqa: PLC0415 - rclpy only when needed

    started: list[bool] = []
    try:
        options = _read_options(args)
        limits = _named_values(args.monitor_limit, '--monitor-limit')
        delay_s = MEASURED_DELAY if args.delay_s is None else _checked('--delay-s', args.delay_s)
        blend_s = StreamSettings.blend_s if args.blend_s is None else _checked('--blend-s', args.blend_s)
        with output_folder(out, 'stream', overwrite=args.overwrite, inputs=(args.file,)) as folder:
            def start() -> None:  # the input is accepted, the graph starts: a killed run stays marked
                write_status(folder.path, INCOMPLETE, STARTED_REASON, file=str(args.file))
                started.append(True)

            try:
                run = run_stream_graph(args.file, folder.path, config, on_start=start, realtime=args.realtime,
                                       initial_posture=args.posture, point=args.track_point, read_options=options,
                                       delay_s=delay_s, blend_s=blend_s,
                                       processes=args.processes, pin_cpus=not args.no_pin_cpus,
                                       measure_latency=args.measure_latency, monitor=args.monitor,
                                       monitor_limits=limits, rotation_weight_m=args.rotation_weight_m,
                                       foxglove_port=args.foxglove)
            except (TaskError, JawSimError, InverseError, OSError, KeyboardInterrupt) as err:
                if started:
                    write_status(folder.path, INCOMPLETE, _failure_reason(err), file=str(args.file))
                raise
            _write_stream_summary(folder.path, args.file, run)
            if run.exit_status == 0 and not run.interrupted_late:
                folder.commit()
    except (TaskError, JawSimError, InverseError, OSError, KeyboardInterrupt) as err:
        print(f'jaw-lab stream: {_failure_reason(err)}', file=sys.stderr)
        return (EXIT_INTERRUPTED if isinstance(err, KeyboardInterrupt) else
                EXIT_FAILED if isinstance(err, OSError) else EXIT_BAD_INPUT)
    _print_stream_run(run, folder.relocated(run.bag_path))
    _print_source_report(run.source_report)
    return run.exit_status or (EXIT_INTERRUPTED if run.interrupted_late else 0)


def _failure_reason(err: BaseException) -> str:
    """Why a stream run did not run or finish: interrupted, a file that could not be written, or refused."""
    if isinstance(err, KeyboardInterrupt):
        return 'interrupted (Ctrl-C or SIGTERM) before the graph ran'
    return f'{err.filename}: {err.strerror}' if isinstance(err, OSError) else f'refused: {err}'


def _checked(option: str, value_s: float) -> float:
    """``value_s`` if it is a time in [0, 1] s, else a TaskError naming ``option`` and the range."""
    if not 0.0 <= value_s <= 1.0:
        raise TaskError(f'{option} {value_s!r}: a time in [0, 1] s')
    return value_s


def _print_stream_run(run: Any, bag: Path) -> None:
    """The summary of a :class:`~jaw_tasks.ros.stream_graph.StreamGraphRun` (its bag now at ``bag``) on stdout."""
    ending = run.ending
    print(f'bag: {bag}')
    print(f'steps {run.steps}, late {run.late_steps}; samples {run.samples}: sent {run.sent}, dropouts {run.dropouts}; '
          f'stream events {run.stream_events}')
    if ending is not None and ending.states_sent:
        print(f'controller answered {ending.states_answered} of {ending.states_sent} states '
              f'({100 * ending.answer_rate:.1f} %; the others were stale and dropped)')
    print(f'answers latency-compensated (for a later step than their state): {run.compensated_steps}')
    if run.tracking is not None:
        e = run.tracking.error_m * 1e3
        delayed = f' (read {1e3 * run.delay_s:.1f} ms in the past, as tracked)' if run.delay_s else ''
        print(f'incisor error against the stream{delayed}: mean {e.mean():.4f} mm, max {e.max():.4f} mm')
    if run.sample_age_s:
        ages = sorted(run.sample_age_s)
        print(f'newest sample when answered: {1e3 * ages[len(ages) // 2]:+.1f} ms '
              f'(median; negative = ahead of the step)')
    if ending is not None and not ending.complete:
        at = f' at t = {ending.stopped_at_s:.3f} s' if ending.stopped_at_s is not None else ''
        print(f'the run ended early ({ending.ending}{at}): {ending.reason}', file=sys.stderr)
    for error in run.errors:
        print(f'error: {error}', file=sys.stderr)


def _write_stream_summary(out: Path, file: Path, run: Any) -> None:
    """``out/summary.json`` of a stream run: complete, or incomplete with the reason; the counts in SI units."""
    from jaw_tasks.core.outputs import COMPLETE, write_status  # noqa: PLC0415 - loaded when run

    ending = run.ending
    content: dict[str, Any] = {'file': str(file), 'bag': str(run.bag_path), 'exit_status': run.exit_status,
                               'delay_s': run.delay_s, 'stream_events': run.stream_events,
                               'source': run.source_report, **(ending.as_dict() if ending is not None else {})}
    if run.tracking is not None:
        content.update(incisor_error_mean_m=float(run.tracking.error_m.mean()),
                       incisor_error_max_m=float(run.tracking.error_m.max()))
    if run.exit_status == 0 and not run.interrupted_late:
        write_status(out, COMPLETE, **content)
        return
    reason = ('interrupted (Ctrl-C or SIGTERM)' + ('; the bag is complete' if run.interrupted_late else '')
              if run.exit_status == EXIT_INTERRUPTED or run.interrupted_late else run.reason)
    write_status(out, INCOMPLETE, reason, **content)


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
    from jaw_tasks.io.registration import write_marker_coordinates  # noqa: PLC0415 - loaded when run
    from jaw_tasks.wire.messages import STATE, quaternion_xyzw, state_from_cdr  # noqa: PLC0415 - loaded when run

    path = args.c3d or args.trc or args.csv
    fmt = 'c3d' if args.c3d else 'trc' if args.trc else 'csv'
    check_bag_path(args.bag)
    check_out_file(path, overwrite=args.overwrite, inputs=(args.bag,), option=f'--{fmt}')
    if fmt == 'trc':  # the body coordinates written beside it: refused the same way
        check_out_file(body_coordinates_path(path), overwrite=args.overwrite, inputs=(args.bag,), option='--trc')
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
        body_file = body_coordinates_path(path) if fmt == 'trc' else None
        if body_file is not None and recording.marker_body_m is not None:
            with replaced_file(body_file) as partial:
                write_marker_coordinates(partial, recording.marker_names, recording.marker_body_m,
                                         length_unit=args.length_unit,
                                         comment=f"jaw body-frame coordinates of {path.name}'s markers")
    except (TaskError, JawSimError) as err:
        print(f'error: {err}', file=sys.stderr)
        return 2
    print(f'{path}: {recording.n} samples at {args.rate_hz:g} Hz ({", ".join(recording.marker_names)}; '
          f'{"pose + markers" if fmt == "csv" else "markers"})')
    if body_file is not None:
        print(f"{body_file}: the markers' jaw body coordinates; stream the file back with "
              f'`jaw-lab stream {path} --marker-body-coordinates {body_file}`')
    return 0


def body_coordinates_path(path: Path) -> Path:
    """Where ``export --trc FILE`` writes its markers' body coordinates: ``FILE`` with suffix ``.body.csv``."""
    return path.with_suffix('.body.csv')
