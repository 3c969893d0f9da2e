"""``jaw-lab bag repair BAG``: recover a bag whose writer was killed (see :mod:`jaw_tasks.bag.repair`)."""
from __future__ import annotations

import argparse
from pathlib import Path

from jaw_tasks.app.errors import EXIT_OK
from jaw_tasks.core.output_paths import check_writable_dir


def add_bag(sub: argparse._SubParsersAction) -> None:
    """Register ``bag`` with its subcommand ``repair``."""
    p = sub.add_parser('bag', help='bag tools (repair)', description='Tools for recorded bags.')
    tools = p.add_subparsers(dest='bag_command', required=True, metavar='TOOL')
    repair = tools.add_parser('repair', help='rebuild metadata.yaml and a closed MCAP file from the complete '
                              'chunks of a bag whose writer died',
                              description='Rewrite the complete chunks of a bag whose writer was killed as a closed '
                              'bag (readable by rosbags, ros2 bag and mcap_ros2), marked incomplete; the damaged '
                              'file is kept as <file>.damaged. A closed, readable bag is left as it is.')
    repair.add_argument('bag', type=Path, help='bag folder')
    repair.set_defaults(func=repair_command)


def repair_command(args: argparse.Namespace) -> int:
    """Execute ``jaw-lab bag repair``."""
    from jaw_tasks.bag.reader import check_bag_path  # noqa: PLC0415 - mcap only when needed
    from jaw_tasks.bag.repair import repair_bag  # noqa: PLC0415 - mcap only when needed

    check_bag_path(args.bag)
    check_writable_dir(args.bag, 'BAG')
    result = repair_bag(args.bag)
    if not result.repaired:
        print(f'{result.folder}: closed and readable ({result.messages} messages); nothing to repair')
    else:
        kept = ', '.join(p.name for p in result.kept)
        print(f'{result.folder}: recovered {result.messages} messages ({result.problem}); '
              f'damaged file kept as {kept}; the bag is marked incomplete')
    return EXIT_OK
