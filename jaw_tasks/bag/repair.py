"""Recover a bag whose writer died: rewrite its complete chunks as a closed bag with ``metadata.yaml``.

A writer killed by SIGKILL (or a power cut) leaves ``<name>_0.mcap`` without its summary and
footer and the folder without ``metadata.yaml``: rosbags, ``ros2 bag`` and mcap_ros2 refuse it,
although every chunk handed to the operating system is intact (:class:`jaw_tasks.bag.writer.BagWriter`).
:func:`repair_bag` reads those chunks (:func:`jaw_tasks.bag.reader.read_bag` with
``allow_truncated``), writes them, with their times, sequence numbers and QoS, as a new closed bag
beside the old one, and only then moves it in: the damaged file is kept as ``<file>.damaged``,
the recovered bag is marked incomplete (:mod:`jaw_tasks.bag.status`) with what was recovered.
"""
from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import NamedTuple

from jaw_tasks.bag.reader import read_bag
from jaw_tasks.bag.status import mark_bag
from jaw_tasks.bag.writer import DEFAULT_QOS_PROFILES_YAML, BagWriter
from jaw_tasks.core.errors import BagError
from jaw_tasks.core.outputs import INCOMPLETE

DAMAGED_SUFFIX = '.damaged'


class Repair(NamedTuple):
    """Outcome of :func:`repair_bag`."""

    folder: Path
    repaired: bool
    """False if the bag was readable and closed already (nothing was changed)."""
    messages: int
    """Messages in the (recovered) bag."""
    problem: str
    """What was wrong ('' if nothing)."""
    kept: tuple[Path, ...]
    """The damaged files, renamed ``*.damaged``."""


def repair_bag(folder: Path | str) -> Repair:
    """Rebuild the bag folder ``folder`` from the complete chunks of its MCAP file(s).

    Raises
    ------
    BagError
        ``folder`` is not a bag folder, or no message can be recovered.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise BagError(f'{folder}: not a bag folder (bag repair takes the folder holding the .mcap file)')
    closed = (folder / 'metadata.yaml').exists()
    contents = read_bag(folder, allow_truncated=True)
    if closed and not contents.truncated:
        return Repair(folder, False, contents.message_count(), '', ())
    problem = contents.problem or 'no metadata.yaml: the writer did not close the bag'
    if contents.message_count() == 0:
        raise BagError(f'{folder}: nothing to recover ({problem})')
    work = folder.parent / f'.{folder.name}.repair'
    shutil.rmtree(work, ignore_errors=True)
    staged = work / folder.name
    records = sorted(((r.log_time_ns, topic, r) for topic, rs in contents.records.items() for r in rs),
                     key=lambda item: item[0])
    with BagWriter(staged) as writer:
        for info in contents.topics:
            writer.add_topic(info.name, info.type_name, info.offered_qos_profiles or DEFAULT_QOS_PROFILES_YAML)
        for _, name, record in records:
            writer.write(name, record.data, record.log_time_ns, record.publish_time_ns, sequence=record.sequence)
    reason = f'recovered by jaw-lab bag repair: {contents.message_count()} messages of the complete chunks ({problem})'
    mark_bag(staged, INCOMPLETE, reason)
    kept = []
    for old in sorted(folder.glob('*.mcap')):
        os.replace(old, old.with_name(old.name + DAMAGED_SUFFIX))
        kept.append(old.with_name(old.name + DAMAGED_SUFFIX))
    if closed:
        os.replace(folder / 'metadata.yaml', folder / f'metadata.yaml{DAMAGED_SUFFIX}')
    os.replace(writer.mcap_path, folder / writer.mcap_path.name)
    os.replace(staged / 'metadata.yaml', folder / 'metadata.yaml')  # last: the bag is closed from here on
    shutil.rmtree(work, ignore_errors=True)
    return Repair(folder, True, contents.message_count(), problem, tuple(kept))
