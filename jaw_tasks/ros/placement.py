"""Where the node processes of ``jaw-lab run --processes`` run: CPUs, and the scheduling of DDS threads.

Both are measured choices for the lock-step graph on this 2-core machine (docs/performance.md): the
simulator and the controller take turns on the critical path, so they share one CPU, and their DDS
threads must not preempt their Python threads.
"""
from __future__ import annotations

import os
from collections.abc import Collection, Iterable
from pathlib import Path

__all__ = ['CRITICAL_PAIR', 'batch_dds_threads', 'cpu_plan']

#: The nodes on the lock-step critical path (they take turns): one CPU in process mode.
CRITICAL_PAIR = ('simulator', 'inverse_controller')


def cpu_plan(names: Iterable[str], available: set[int] | None = None) -> dict[str, set[int]]:
    """CPUs per node process (of ``names``): the lock-step pair on one CPU, the others on the rest.

    The simulator and the controller take turns (each waits for the other's message), so sharing one
    CPU costs them nothing and keeps the recorder and the streamer, which run beside them, off that
    CPU. With a single CPU available every process gets it.
    """
    cpus = sorted(os.sched_getaffinity(0) if available is None else available)
    pair, rest = {cpus[0]}, set(cpus[1:]) or {cpus[0]}
    return {name: pair if name in CRITICAL_PAIR else rest for name in names}


def batch_dds_threads(pid: int, done: Collection[int] = ()) -> set[int]:
    """Give the DDS threads of process ``pid`` (named ``dds.*`` by Fast DDS) ``SCHED_BATCH``.

    A batch thread does not preempt the running thread when it wakes up. In the lock-step pair,
    which shares one CPU, the DDS threads (shared-memory listener, events) otherwise woke up about
    10 times per step and preempted the node's Python thread each time (``nonvoluntary_ctxt_switches``
    of the main thread: 11 per step); as batch threads they run when it blocks, waiting for the
    other's message. Threads in ``done`` are skipped; returns the thread ids now batch. A process
    that has ended, or a platform without ``/proc`` or ``SCHED_BATCH``, gives an empty set.
    """
    batch = getattr(os, 'SCHED_BATCH', None)
    if batch is None:
        return set()
    changed = set()
    try:
        for tid in map(int, os.listdir(f'/proc/{pid}/task')):
            if tid in done or not Path(f'/proc/{pid}/task/{tid}/comm').read_text().startswith('dds.'):
                continue
            os.sched_setscheduler(tid, batch, os.sched_param(0))
            changed.add(tid)
    except (OSError, ValueError):  # the process or the thread has ended meanwhile
        pass
    return changed
