"""``jaw-lab report``, ``jaw-lab replay`` and ``jaw-lab experiments``: working with recorded runs.

Each ``add_*`` registers one subcommand whose ``func`` returns the exit code. The heavy modules
(matplotlib, rclpy) are imported when a command runs, not when the parser is built.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from jaw_sim.errors import JawSimError
from jaw_tasks.app.commands_run import default_out_dir, load_run_config
from jaw_tasks.core.errors import TaskError

#: ``--open-loop`` fails (exit 1) above this incisor deviation, m.
OPEN_LOOP_TOLERANCE_M = 1e-6
#: Exit status of a replay stopped by Ctrl-C.
EXIT_INTERRUPTED = 130


def add_report(sub: argparse._SubParsersAction) -> None:
    """Register ``report``."""
    p = sub.add_parser('report', help='paper-style report (Markdown + HTML, figures) of recorded bags',
                       description='Write tables and figures like the paper\'s for one or more bags, one column '
                       'group per bag. Exit 1 if a bag cannot be read (the others are still reported).')
    p.add_argument('bags', nargs='+', type=Path, help='bag folders or .mcap files')
    p.add_argument('--out', type=Path, help='output folder (default: out/report-<UTC date-time>)')
    p.set_defaults(func=report_command)


def report_command(args: argparse.Namespace) -> int:
    """Execute ``jaw-lab report`` (of a study folder: the study report)."""
    from jaw_tasks.app.commands_study import is_study_dir, study_report_command  # noqa: PLC0415

    if len(args.bags) == 1 and is_study_dir(args.bags[0]):
        return study_report_command(argparse.Namespace(study_dir=args.bags[0]))
    from jaw_tasks.analysis.report import write_report  # noqa: PLC0415 - matplotlib only when needed

    try:
        # fork=True: this process has no DDS threads
        result = write_report(args.bags, args.out or default_out_dir('report'), fork=True)
    except TaskError as err:
        print(f'error: {err}', file=sys.stderr)
        return 2
    print(f'wrote {result.html} and {result.markdown} ({len(result.runs)} of {len(args.bags)} bags)')
    return 0 if result.ok else 1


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
    from jaw_tasks.ros.replay import open_loop, replay  # noqa: PLC0415 - rclpy only when needed

    try:
        if args.open_loop:
            result = open_loop(args.bag)
            print(f'open loop: largest incisor deviation {result.max_deviation_m:.3g} m at t = '
                  f'{result.at_t_s:.3f} s over {result.n_steps} steps')
            return 0 if result.max_deviation_m < OPEN_LOOP_TOLERANCE_M else 1
        played = replay(args.bag, args.rate, wait_for_subscribers=args.wait_for_subscribers, delay_s=args.delay_s,
                        topics=args.topics)
    except TaskError as err:
        print(f'error: {err}', file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print('replay interrupted', file=sys.stderr)
        return EXIT_INTERRUPTED
    print(f'replayed {played.messages} messages on {played.topics} topics: {played.bag_duration_s:.3f} s of '
          f'recording in {played.wall_time_s:.3f} s')
    return 0


def add_experiments(sub: argparse._SubParsersAction) -> None:
    """Register ``experiments``."""
    p = sub.add_parser('experiments', help="run the paper's experiments through the ROS graph and report them",
                       description="REST->OPEN, OPEN->CLOSE, and the clenches at DEV15, DEV10 and IP at their "
                       "bite-force capacity and at the paper's target, one bag each, then the combined report.")
    p.add_argument('--out', type=Path, help='output folder (default: out/experiments-<UTC date-time>); '
                   'must not exist or be empty')
    p.add_argument('--processes', action='store_true', help='one process per node, as `ros2 run` would')
    p.add_argument('--config', type=Path, help='YAML run configuration, e.g. a calibrated patient '
                   '(keys: h_s, model, controller, controller_model; see config/run.yaml)')
    p.set_defaults(func=experiments_command)


def experiments_command(args: argparse.Namespace) -> int:
    """Execute ``jaw-lab experiments``."""
    from jaw_tasks.app.paper_experiments import run_experiments  # noqa: PLC0415 - rclpy only when needed

    try:
        config = load_run_config(args.config)
        result = run_experiments(args.out or default_out_dir('experiments'), processes=args.processes, config=config)
    except (JawSimError, TaskError) as err:
        print(f'error: {err}', file=sys.stderr)
        return 2
    for failure in result.failures:
        print(f'failed: {failure}', file=sys.stderr)
    print(f'report: {result.report.html.resolve()} (Markdown: {result.report.markdown.resolve()})')
    return 0 if result.ok else 1
