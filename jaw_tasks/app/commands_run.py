"""``jaw-lab run TASK``: one task, through the ROS graph (default) or the library (``--no-ros``).

Writes into the output folder: ``timeseries.csv`` (one row per step, SI units), ``summary.json``
(the paper-style numbers, the configuration used) and, through ROS, the MCAP bag; prints the
paper-style summary table.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

from jaw_sim.config import dataclass_from_mapping, load_yaml
from jaw_tasks.app.errors import (
    EXIT_BAD_INPUT,
    EXIT_FAILED,
    EXIT_INTERRUPTED,
    PROJECT_ERRORS,
    describe,
    is_interrupt,
    one_line,
    report_error,
)
from jaw_tasks.app.foxglove_option import add_foxglove_option
from jaw_tasks.app.preflight import make_task_checked, require_ros
from jaw_tasks.core.config_check import check_run_config
from jaw_tasks.core.errors import InputError
from jaw_tasks.core.output_paths import OutputFolder, check_out_dir, output_folder
from jaw_tasks.core.outputs import (
    COMPLETE,
    INCOMPLETE,
    STARTED_REASON,
    naming,
    write_status,
)

#: Task names (``jaw_tasks.core.tasks.TASKS``), listed here so that ``jaw-lab --help`` stays fast.
TASK_NAMES = ('clench_dev10', 'clench_dev15', 'clench_ip', 'clench_release', 'open_to_close', 'rest_to_open',
              'wide_open')


def add_run(sub: argparse._SubParsersAction) -> None:
    """Register ``run``."""
    p = sub.add_parser('run', help='run one task and print its paper-style summary',
                       description=__doc__.splitlines()[0])
    p.add_argument('task', choices=TASK_NAMES, help='task to run')
    p.add_argument('--out', type=Path, help='output folder (default: out/<task>-<UTC date-time>); must not '
                   'exist or be empty')
    p.add_argument('--config', type=Path, help='YAML run configuration (keys: h_s, model, controller, '
                   'controller_model; see config/run.yaml)')
    p.add_argument('--h-s', type=float, help='time step, s (overrides the configuration)')
    p.add_argument('--bite-force-N', type=float, help='bite-force target of a clench, N')
    p.add_argument('--duration-s', type=float, help='movement duration, s')
    p.add_argument('--no-ros', action='store_true', help='run the library loop without ROS')
    p.add_argument('--processes', action='store_true', help='one process per node, as `ros2 run` would')
    p.add_argument('--realtime', action='store_true', help='simulate on the wall clock instead of lock-step '
                   '(late activations hold the previous ones and are counted)')
    p.add_argument('--no-pin-cpus', action='store_true', help='with --processes: leave the CPU placement of the '
                   'node processes and their threads to the scheduler (default: simulator and controller share '
                   'one CPU, their DDS threads SCHED_BATCH)')
    p.add_argument('--clock-period-steps', type=int, metavar='N',
                   help='lock-step: publish /clock every N steps (1: every step; default '
                   'jaw_tasks.ros.graph.CLOCK_PERIOD_STEPS, see docs/graph.md "Timing")')
    add_foxglove_option(p)
    add_overwrite(p)
    p.set_defaults(func=run_command)


def load_run_config(path: Path | None, h_s: float | None = None) -> Any:
    """The run configuration (``RunConfig``) from a YAML file or the defaults, ``h_s`` overridden if given."""
    from jaw_tasks.core.loop import RunConfig  # noqa: PLC0415 - loaded when run

    mapping: dict[str, Any] = load_yaml(path) if path else {}
    if h_s is not None:
        mapping['h_s'] = h_s
    return dataclass_from_mapping(RunConfig, mapping, str(path) if path else 'run')


def default_out_dir(name: str) -> Path:
    """``out/<name>-<UTC date-time>``: a fresh folder for each run, so re-running never collides."""
    return Path('out') / f'{name}-{time.strftime("%Y%m%d-%H%M%S", time.gmtime())}'


def add_overwrite(parser: argparse.ArgumentParser) -> None:
    """Add ``--overwrite`` (replace an earlier output of the same sub-command, once the new one is complete)."""
    parser.add_argument('--overwrite', action='store_true', help='replace --out if it is an earlier output of this '
                        'sub-command, once the new one is complete (default: refuse an existing output)')


def run_command(args: argparse.Namespace) -> int:
    """Execute ``jaw-lab run``; returns the exit code (0 ok, 1 a run failed, 2 bad input, 130 interrupted)."""
    debug = bool(getattr(args, 'debug', False))
    out = args.out or default_out_dir(args.task)
    try:
        config = load_run_config(args.config, args.h_s)
        options = {k: v for k, v in (('bite_force_N', args.bite_force_N), ('duration_s', args.duration_s))
                   if v is not None}
        task = make_task_checked(args.task, config.model, options, TASK_NAMES)
        task.n_steps(config.h_s)  # InputError if the run would have no step
        if args.clock_period_steps is not None and args.clock_period_steps < 1:
            raise InputError(f'--clock-period-steps: {args.clock_period_steps} is not a whole number >= 1')
        if args.no_ros and (args.processes or args.realtime):
            raise InputError('--processes and --realtime need the ROS graph (drop --no-ros)')
        if args.no_ros and args.foxglove is not None:
            raise InputError('--foxglove needs the ROS graph (drop --no-ros)')
        if not args.no_ros:
            require_ros()
            from jaw_tasks.ros.graph import check_graph_config  # noqa: PLC0415 - rclpy only for the graph
            check_graph_config(config)
        check_out_dir(out, 'run', overwrite=args.overwrite)
        check_run_config(config, str(args.config or 'run'))
    except (*PROJECT_ERRORS, OSError) as err:
        return report_error('run', err, debug=debug, code=EXIT_BAD_INPUT)
    with output_folder(out, 'run', overwrite=args.overwrite) as folder:  # InputError (exit 2) if locked
        return _run_into(folder, args, task, config, options)


def _run_into(folder: OutputFolder, args: argparse.Namespace, task: Any, config: Any,
              options: dict[str, float]) -> int:
    """Run ``task`` writing into ``folder``; commit it when the run is complete; returns the exit code."""
    from jaw_tasks.core.goals import missed_goals  # noqa: PLC0415 - loaded when run
    from jaw_tasks.core.loop import run_task  # noqa: PLC0415 - loaded when run
    from jaw_tasks.core.summary import format_summary, summarize  # noqa: PLC0415 - loaded when run

    debug = bool(getattr(args, 'debug', False))
    out = folder.path
    write_status(out, INCOMPLETE, STARTED_REASON, task=task.name)
    started = time.perf_counter()
    bag: Path | None = out / 'bag'
    domain: dict[str, Any] = {}
    try:
        if args.no_ros:
            series, bag = run_task(task, config), None
        else:
            claimed = not os.environ.get('ROS_DOMAIN_ID', '').strip()
            from jaw_tasks.ros.graph import (  # noqa: PLC0415 - loaded when run
                CLOCK_PERIOD_STEPS,
                LOOKAHEAD_STEPS,
                run_graph,
            )
            period = args.clock_period_steps or CLOCK_PERIOD_STEPS
            graph = run_graph(args.task, config, out, processes=args.processes, realtime=args.realtime,
                              task_options=options, clock_period_steps=period,
                              lookahead_steps=max(LOOKAHEAD_STEPS, period), pin_cpus=not args.no_pin_cpus,
                              foxglove_port=args.foxglove)
            if graph.exit_status != 0 or graph.series is None:
                why = 'interrupted' if graph.exit_status == EXIT_INTERRUPTED else 'the graph failed'
                errors = '; '.join(map(one_line, graph.errors)) or 'incomplete run'  # a node's traceback as one line
                reason = f'{why} (exit {graph.exit_status}): {errors}'
                write_status(out, INCOMPLETE, reason, task=task.name, bag=graph.bag_path, steps=graph.steps)
                print(f'jaw-lab run: {task.name}: {reason}; bag kept at {graph.bag_path}', file=sys.stderr)
                return graph.exit_status or EXIT_FAILED
            series, bag = graph.series, graph.bag_path
            domain = {'ros_domain': {'id': int(os.environ['ROS_DOMAIN_ID']), 'claimed': claimed}}
            if graph.rejected_frames:
                print(f'jaw-lab run: warning: {graph.rejected_frames} bad /jaw/target_pose frames were rejected '
                      '(the previous target held; reasons in the controller log)', file=sys.stderr)
            if graph.late_steps:
                print(f'jaw-lab run: warning: real time: {graph.late_steps} of {graph.steps} steps had no fresh '
                      f'activations and held the previous ones (the graph is slower than 1/h_s; see docs/graph.md '
                      f'"Real time"; try a larger --h-s)', file=sys.stderr)
        wall = time.perf_counter() - started
        summary = summarize(series, hold_from_s=task.force_ramp_s if task.is_clench else None)
        partial = out / '.timeseries.csv.tmp'
        try:
            series.to_csv(partial).replace(out / 'timeseries.csv')
        except OSError as err:  # a full disk: name the file, leave no partial copy
            partial.unlink(missing_ok=True)
            raise naming(err, out / 'timeseries.csv') from err
    except (*PROJECT_ERRORS, OSError, KeyboardInterrupt, SystemError) as err:
        if isinstance(err, SystemError) and not is_interrupt(err):
            raise
        kept = f'; the bag is complete: {bag}' if bag is not None and (bag / 'metadata.yaml').exists() else ''
        reason = f'{"" if is_interrupt(err) else "failed: "}{describe(err)}{kept}'
        write_status(out, INCOMPLETE, reason, task=task.name, bag=bag)
        return report_error('run', err, debug=debug, message=f'{task.name}: {reason}')
    warnings = missed_goals(summary)
    bag = folder.final_path(bag) if bag is not None else None
    write_status(out, COMPLETE, task=task.name, warnings=warnings, summary=summary, wall_time_s=wall,
                 config=asdict(config), bag=bag, **domain)
    folder.commit()
    print(format_summary(summary, f'{task.name} ({series.n} steps, {wall:.2f} s wall)'))
    for warning in warnings:
        print(f'WARNING: {warning}')
        print(f'jaw-lab run: warning: {task.name}: {warning}', file=sys.stderr)
    print(f'wrote {folder.final}/timeseries.csv, {folder.final}/summary.json' + (f', bag {bag}' if bag else ''))
    return 0
