"""``jaw-lab report``, ``replay``, ``experiments`` and ``compare``: working with recorded runs.

Each ``add_*`` registers one subcommand whose ``func`` returns the exit code. The heavy modules
(matplotlib, rclpy) are imported when a command runs, not when the parser is built.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from jaw_tasks.app.commands_run import add_overwrite, default_out_dir, load_run_config
from jaw_tasks.app.errors import EXIT_FAILED, EXIT_OK
from jaw_tasks.app.preflight import require_ros
from jaw_tasks.core.output_paths import check_out_dir

#: ``jaw-lab experiments --tasks`` choices (``jaw_tasks.app.paper_experiments``: MOVEMENTS + CLENCHES +
#: CONTACT_TASKS).
EXPERIMENT_TASKS = ('rest_to_open', 'open_to_close', 'clench_dev15', 'clench_dev10', 'clench_ip', 'wide_open',
                    'clench_release')
#: ``--open-loop`` fails (exit 1) above this incisor deviation, m.
OPEN_LOOP_TOLERANCE_M = 1e-6


def add_report(sub: argparse._SubParsersAction) -> None:
    """Register ``report``."""
    p = sub.add_parser('report', help='paper-style report (Markdown + HTML, figures) of recorded bags',
                       description='Write tables and figures like the paper\'s for one or more bags, one column '
                       'group per bag. Exit 1 if a bag cannot be read (the others are still reported).')
    p.add_argument('bags', nargs='+', type=Path, help='bag folders or .mcap files')
    p.add_argument('--out', type=Path, help='output folder (default: out/report-<UTC date-time>); must not '
                   'exist or be empty')
    add_overwrite(p)
    p.set_defaults(func=report_command)


def report_command(args: argparse.Namespace) -> int:
    """Execute ``jaw-lab report`` (of a study folder: the study report)."""
    from jaw_tasks.app.commands_study import is_study_dir, study_report_command  # noqa: PLC0415

    if len(args.bags) == 1 and is_study_dir(args.bags[0]):
        return study_report_command(argparse.Namespace(study_dir=args.bags[0]))
    from jaw_tasks.bag.reader import check_bag_path  # noqa: PLC0415 - mcap only when needed

    out = args.out or default_out_dir('report')
    for bag in args.bags:
        check_bag_path(bag)
    check_out_dir(out, 'report', overwrite=args.overwrite, inputs=args.bags)
    from jaw_tasks.analysis.report import write_report  # noqa: PLC0415 - matplotlib only when needed

    result = write_report(args.bags, out, fork=True, overwrite=args.overwrite)  # fork: no DDS threads here
    from jaw_tasks.analysis.foxglove_layout import write_layout  # noqa: PLC0415
    for run in result.runs:  # beside each bag: its Foxglove layout
        print(f'Foxglove layout: {write_layout(run.bag, run.series.activation_names, run.series.constraint_names)}')
    incomplete = [r.label for r in result.runs if r.incomplete]
    print(f'wrote {result.html} and {result.markdown} ({len(result.runs)} of {len(args.bags)} bags'
          + (f'; incomplete runs: {", ".join(incomplete)}' if incomplete else '') + ')')
    return EXIT_OK if result.ok else EXIT_FAILED


def add_replay(sub: argparse._SubParsersAction) -> None:
    """Register ``replay``."""
    p = sub.add_parser('replay', help='republish a bag with its original timing, or re-simulate it open loop',
                       description='Republish every recorded topic (raw bytes, recorded QoS, original timing) as '
                       '`ros2 bag play` would; with --open-loop, feed only the recorded activations to a fresh '
                       'simulator and report the largest incisor deviation from the recording.')
    p.add_argument('bag', type=Path, help='bag folder or .mcap file')
    p.add_argument('--rate', type=float, default=1.0, help='playback speed factor (default 1)')
    p.add_argument('--wait-for-subscribers', type=int, default=0, metavar='N',
                   help='before playing, wait until every topic has N subscribers')
    p.add_argument('--delay-s', type=float, default=0.0, help='then wait this long before playing, s')
    p.add_argument('--topics', nargs='+', help='only these topics')
    p.add_argument('--open-loop', action='store_true', help='re-simulate instead of republishing (no ROS)')
    p.set_defaults(func=replay_command)


def replay_command(args: argparse.Namespace) -> int:
    """Execute ``jaw-lab replay``."""
    from jaw_tasks.bag.reader import check_bag_path  # noqa: PLC0415 - mcap only when needed

    check_bag_path(args.bag)
    if not args.open_loop:
        require_ros(alternative='--open-loop')
    from jaw_tasks.ros.replay import open_loop, replay  # noqa: PLC0415 - rclpy only when needed

    if args.open_loop:
        result = open_loop(args.bag)
        print(f'open loop: largest incisor deviation {result.max_deviation_m:.3g} m at t = '
              f'{result.at_t_s:.3f} s over {result.n_steps} steps')
        return EXIT_OK if result.max_deviation_m < OPEN_LOOP_TOLERANCE_M else EXIT_FAILED
    played = replay(args.bag, args.rate, wait_for_subscribers=args.wait_for_subscribers, delay_s=args.delay_s,
                    topics=args.topics)
    print(f'replayed {played.messages} messages on {played.topics} topics: {played.bag_duration_s:.3f} s of '
          f'recording in {played.wall_time_s:.3f} s')
    return 0


def add_experiments(sub: argparse._SubParsersAction) -> None:
    """Register ``experiments``."""
    p = sub.add_parser('experiments', help="run the paper's experiments through the ROS graph and report them",
                       description="REST->OPEN, OPEN->CLOSE, and the clenches at DEV15, DEV10 and IP at their "
                       "bite-force capacity and at the paper's target, then beyond the paper wide_open and "
                       "clench_release with bilateral and with one-sided constraints, one bag each, then the "
                       "combined report.")
    p.add_argument('--out', type=Path, help='output folder (default: out/experiments-<UTC date-time>); '
                   'must not exist or be empty')
    p.add_argument('--processes', action='store_true', help='one process per node, as `ros2 run` would')
    p.add_argument('--config', type=Path, help='YAML run configuration, e.g. a calibrated patient '
                   '(keys: h_s, model, controller, controller_model; see config/run.yaml)')
    p.add_argument('--tasks', nargs='+', choices=EXPERIMENT_TASKS, metavar='TASK',
                   help=f'only these of {", ".join(EXPERIMENT_TASKS)} (default: all)')
    p.add_argument('--duration-s', type=float, help='shorten every run and capacity trial to this length, s '
                   '(a clench ramps its force over at most 40 %% of it); for a quick look')
    add_overwrite(p)
    p.set_defaults(func=experiments_command)


def experiments_command(args: argparse.Namespace) -> int:
    """Execute ``jaw-lab experiments``."""
    from jaw_tasks.core.config_check import check_run_config  # noqa: PLC0415 - the models when run

    require_ros(alternative='')
    config = load_run_config(args.config)
    check_run_config(config, str(args.config or 'experiments'))
    from jaw_tasks.app.paper_experiments import run_experiments  # noqa: PLC0415 - rclpy only when needed

    result = run_experiments(args.out or default_out_dir('experiments'), processes=args.processes, config=config,
                             overwrite=args.overwrite, tasks=args.tasks, duration_s=args.duration_s)
    for failure in result.failures:
        print(f'failed: {failure}', file=sys.stderr)
    print(f'report: {result.report.html.resolve()} (Markdown: {result.report.markdown.resolve()})')
    return EXIT_OK if result.ok else EXIT_FAILED


def add_compare(sub: argparse._SubParsersAction) -> None:
    """Register ``compare``."""
    p = sub.add_parser('compare', help='two `jaw-lab experiments` folders side by side (Markdown + HTML)',
                       description='Read two experiments folders (summary.json and bags) and write their results '
                       'side by side with the difference B - A: Table 2 hinge columns against the paper, clench '
                       'activations at DEV15, DEV10 and IP, bite-force capacity, tracking errors, joint forces. '
                       'Exit 1 if a run is missing, unreadable or incomplete (the comparison is still written).')
    p.add_argument('run_a', type=Path, metavar='RUN_A', help='experiments folder A (e.g. the uncalibrated model)')
    p.add_argument('run_b', type=Path, metavar='RUN_B', help='experiments folder B (e.g. the calibrated patient)')
    p.add_argument('--out', type=Path, help='output folder (default: out/compare-<UTC date-time>); must not exist '
                   'or be empty')
    p.add_argument('--labels', nargs=2, metavar=('A', 'B'), help='names of A and B in the tables (default: the '
                   'folder names)')
    add_overwrite(p)
    p.set_defaults(func=compare_command)


def compare_command(args: argparse.Namespace) -> int:
    """Execute ``jaw-lab compare``."""
    out = args.out or default_out_dir('compare')
    check_out_dir(out, 'compare', overwrite=args.overwrite, inputs=(args.run_a, args.run_b))
    from jaw_tasks.analysis.compare_report import write_comparison  # noqa: PLC0415 - matplotlib only when needed

    result = write_comparison(args.run_a, args.run_b, out, labels=args.labels, overwrite=args.overwrite)
    for problem in result.problems:
        print(f'problem: {problem}', file=sys.stderr)
    print(f'wrote {result.html} and {result.markdown}')
    return EXIT_OK if result.ok else EXIT_FAILED
