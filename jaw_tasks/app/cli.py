"""``jaw-lab``: command-line entry point (run, report, replay, experiments, compare, bag repair, studies, validation).

Each subcommand registers itself from its own module; this file only dispatches.
"""
from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

from jaw_tasks.app.commands_analysis import add_compare, add_experiments, add_replay, add_report
from jaw_tasks.app.commands_bag import add_bag
from jaw_tasks.app.commands_mocap import add_export, add_stream
from jaw_tasks.app.commands_run import add_run
from jaw_tasks.app.commands_study import add_study, add_study_report
from jaw_tasks.app.commands_validate import add_validate
from jaw_tasks.app.errors import run_guarded

#: Functions that add one subcommand each to the ``jaw-lab`` parser.
COMMANDS: list[Callable[[argparse._SubParsersAction], None]] = [add_experiments, add_run, add_report, add_replay,
                                                                 add_bag, add_study, add_study_report, add_validate,
                                                                 add_stream, add_export, add_compare]


def build_parser() -> argparse.ArgumentParser:
    """The ``jaw-lab`` argument parser with every subcommand."""
    parser = argparse.ArgumentParser(prog='jaw-lab', description=__doc__.splitlines()[0],
                                     epilog='exit codes: 0 done, 1 a run or a bag failed, 2 bad input, '
                                     '130 interrupted (docs/troubleshooting.md)')
    parser.add_argument('--debug', action='store_true', help='print the Python traceback of an error')
    sub = parser.add_subparsers(dest='command', required=True, metavar='COMMAND')
    for add in COMMANDS:
        add(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``jaw-lab`` with ``argv`` (default: the process arguments); returns the exit code."""
    args = build_parser().parse_args(argv)
    return run_guarded(args.command, args.func, args)


if __name__ == '__main__':
    sys.exit(main())
