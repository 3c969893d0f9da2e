"""``jaw-lab``: command-line entry point (run, report, replay, experiments).

Each subcommand registers itself from its own module; this file only dispatches.
"""
from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

from jaw_tasks.app.commands_analysis import add_experiments, add_replay, add_report
from jaw_tasks.app.commands_mocap import add_export, add_stream
from jaw_tasks.app.commands_run import add_run

#: Functions that add one subcommand each to the ``jaw-lab`` parser.
COMMANDS: list[Callable[[argparse._SubParsersAction], None]] = [add_experiments, add_run, add_report, add_replay]
COMMANDS += [add_stream, add_export]  # motion capture (jaw_tasks.app.commands_mocap)


def build_parser() -> argparse.ArgumentParser:
    """The ``jaw-lab`` argument parser with every subcommand."""
    parser = argparse.ArgumentParser(prog='jaw-lab', description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest='command', required=True, metavar='COMMAND')
    for add in COMMANDS:
        add(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``jaw-lab`` with ``argv`` (default: the process arguments); returns the exit code."""
    args = build_parser().parse_args(argv)
    return int(args.func(args))


if __name__ == '__main__':
    sys.exit(main())
