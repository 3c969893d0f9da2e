"""A :class:`~jaw_tasks.bag.writer.BagWriter` in a child process, so that writing a bag runs beside the graph.

Python runs one thread at a time, so a recorder that encodes its MCAP records itself (mcap's
writer, about 5-7 µs per message) takes that time from every node of its process.
:class:`BagWriterProcess` only queues each message (a tuple) and sends the queue to a child
process every ``batch_messages`` messages or ``batch_interval_s`` of wall time; the child, free to
run on another CPU, writes it with a :class:`~jaw_tasks.bag.writer.BagWriter` and its flush policy.

What can be lost, and how failures show:

* An error in the child (a disk full, a type without a definition, a time out of range) comes
  back as a :class:`~jaw_tasks.core.errors.RecorderError` from the next call that sends (``send``,
  ``flush``, ``close``, or the ``write`` that fills a batch), with the child's message. The child
  closes the bag with what it wrote before the error.
* The parent dies, even by SIGKILL: the child reads end-of-file, writes what it received and closes
  the bag (summary, ``metadata.yaml``). Lost: the parent's unsent batch, fewer than
  ``batch_messages`` messages queued within ``batch_interval_s`` (if ``send_if_due`` is called
  that often, as the recorder does from a timer).
* The child dies: the bag is readable up to its last complete chunk (``BagWriter``'s guarantee)
  and the parent's next send raises RecorderError.
* The child runs in its own session and ignores SIGINT and SIGTERM, so a Ctrl-C or a signal to the
  parent's process group stops only the parent, which then closes the bag; the child ends when its
  parent closes the bag or is gone.
"""
from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Sequence
from multiprocessing.connection import Connection
from pathlib import Path
from typing import TYPE_CHECKING, Any

from jaw_tasks.bag.writer import DEFAULT_QOS_PROFILES_YAML, BagWriter
from jaw_tasks.core.errors import RecorderError

if TYPE_CHECKING:
    from types import TracebackType

__all__ = ['BagWriterProcess']

# Operations sent to the child, each a tuple starting with its code (``_WRITE``: a list of messages).
_WRITE, _TOPIC, _FLUSH, _CLOSE = 'write', 'topic', 'flush', 'close'
# Replies of the child: (code, payload).
_READY, _DONE, _FAILED = 'ready', 'done', 'failed'


def _serve(conn: Connection) -> None:
    """The child: open the bag it is sent, apply the batches, close the bag at ``close`` or end-of-file."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    try:
        folder, options = conn.recv()
    except EOFError:  # the parent is gone before it said what to open
        return
    writer = BagWriter(folder, **options)
    try:
        writer.open()
    except RecorderError as err:
        conn.send((_FAILED, str(err)))
        return
    conn.send((_READY, None))
    reported = False
    try:
        while True:
            try:
                batch = conn.recv()
            except EOFError:  # the parent is gone: keep what it sent
                return
            for op in batch:
                if op[0] == _WRITE:
                    for message in op[1]:
                        writer.write(*message)
                elif op[0] == _TOPIC:
                    writer.add_topic(*op[1:])
                elif op[0] == _FLUSH:
                    writer.flush(fsync=op[1])
                    conn.send((_DONE, None))
                else:
                    writer.close()
                    conn.send((_DONE, writer.message_count))
                    return
    except RecorderError as err:  # a full disk too: the message names the file
        conn.send((_FAILED, str(err)))
        reported = True
    finally:
        try:
            writer.close()
        except RecorderError as err:
            if not reported:  # the parent is gone: nobody else says it
                print(f'bag writer: {err}', file=sys.stderr)


class BagWriterProcess:
    """A :class:`~jaw_tasks.bag.writer.BagWriter` run by a child process (see the module doc).

    The interface is the writer's: ``open()`` (or ``with``), ``add_topic``, ``write``, ``flush``,
    ``close()``. ``BagWriterProcess(folder, ...)`` validates the writer options and refuses an
    existing folder at once; ``open()`` starts the child, which creates the bag.

    Parameters
    ----------
    folder
        Bag folder to create; must not exist.
    batch_messages
        Send the queued messages to the child when this many are queued.
    batch_interval_s
        ... or when the oldest queued message was queued this long ago (wall clock, s), checked by
        ``write`` and ``send_if_due``.
    start_timeout_s
        Wall time the first send waits for the child to have opened the bag, s.
    **options
        :class:`~jaw_tasks.bag.writer.BagWriter` options (``compression``, ``chunk_size``,
        ``flush_every_messages``, ``flush_interval_ns``).
    """

    def __init__(self, folder: Path | str, *, batch_messages: int = 64, batch_interval_s: float = 0.02,
                 start_timeout_s: float = 60.0, **options: Any) -> None:
        BagWriter(folder, **options)  # validates (creates nothing): errors now, not in the child
        if not isinstance(batch_messages, int) or batch_messages < 1:
            raise RecorderError(f'batch_messages must be a positive integer, got {batch_messages!r}')
        for name, value in (('batch_interval_s', batch_interval_s), ('start_timeout_s', start_timeout_s)):
            if not isinstance(value, (int, float)) or not value > 0:
                raise RecorderError(f'{name} must be a positive number of seconds, got {value!r}')
        self.folder = Path(folder)
        self._options = options
        self._batch_messages, self._batch_interval_s = batch_messages, float(batch_interval_s)
        self._start_timeout_s = float(start_timeout_s)
        self._batch: list[tuple[Any, ...]] = []
        self._batch_since_s = 0.0
        self._batch_count = 0  # messages in the batch
        self._conn: Connection | None = None
        self._process: subprocess.Popen[bytes] | None = None
        self._state = 'new'
        self.message_count = 0
        """Messages queued so far (all of them are written unless an error is raised)."""

    @property
    def pid(self) -> int | None:
        """Process id of the child (None before ``open``)."""
        return None if self._process is None else self._process.pid

    def open(self) -> None:
        """Start the child, which creates the bag folder and the MCAP file.

        Raises
        ------
        RecorderError
            If the writer was opened before, or the child cannot be started.
        """
        if self._state != 'new':
            raise RecorderError(f'bag {self.folder} was opened before; a BagWriterProcess cannot be reopened')
        ours, theirs = socket.socketpair()
        env = dict(os.environ)  # this checkout importable, as for the node processes (-P: not the cwd's)
        root = str(Path(__file__).resolve().parents[2])
        env['PYTHONPATH'] = os.pathsep.join([root, *filter(None, [env.get('PYTHONPATH')])])
        try:
            self._process = subprocess.Popen(
                [sys.executable, '-P', '-m', __name__, str(theirs.fileno())], pass_fds=(theirs.fileno(),),
                stdin=subprocess.DEVNULL, env=env, start_new_session=True)  # no terminal Ctrl-C
        except OSError as err:
            ours.close()
            raise RecorderError(f'cannot start the bag writer process for {self.folder}: {err}') from err
        finally:
            theirs.close()  # the child's end lives in the child: its exit is then our end-of-file
        self._conn = Connection(ours.detach())
        self._conn.send((str(self.folder), self._options))
        self._state = 'starting'

    def add_topic(self, topic: str, type_name: str, qos_profiles_yaml: str = DEFAULT_QOS_PROFILES_YAML) -> None:
        """Queue the registration of a topic (see :meth:`BagWriter.add_topic`; errors come with the next send)."""
        self._queue((_TOPIC, topic, type_name, qos_profiles_yaml))

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int | None = None) -> None:
        """Queue one serialized message (see :meth:`BagWriter.write`); send the batch if it is full or due."""
        self.write_many([(topic, data, log_time_ns, publish_time_ns)])

    def write_many(self, messages: Sequence[tuple[str, bytes, int, int | None]]) -> None:
        """Queue ``(topic, data, log_time_ns, publish_time_ns)`` messages as one operation (see :meth:`write`).

        The child checks and writes them in order. Cheaper per message than :meth:`write`: the
        recorder hands each poll over this way.
        """
        if not messages:
            return
        self._queue((_WRITE, messages))
        self.message_count += len(messages)
        self._batch_count += len(messages)
        if (self._batch_count >= self._batch_messages
                or time.monotonic() - self._batch_since_s >= self._batch_interval_s):
            self.send()

    def send_if_due(self) -> None:
        """Send the queued messages if the oldest was queued ``batch_interval_s`` ago or more."""
        if self._batch and time.monotonic() - self._batch_since_s >= self._batch_interval_s:
            self.send()

    def send(self) -> None:
        """Send the queued operations to the child.

        Raises
        ------
        RecorderError
            If the writer is not open, the child failed (its message), ended, or did not start.
        """
        conn = self._require_open()
        if self._state == 'starting':
            self._reply(_READY, self._start_timeout_s, 'open the bag')
            self._state = 'open'
        if conn.poll():  # only a failure comes unasked
            self._reply(_DONE, 0.0, 'write')
        try:
            conn.send(self._batch)
        except OSError as err:
            raise RecorderError(self._ended(f'cannot send to it: {err}')) from err
        self._batch, self._batch_count = [], 0

    def flush(self, *, fsync: bool = False) -> None:
        """Send everything queued and wait until the child has closed its chunk (see :meth:`BagWriter.flush`)."""
        self._queue((_FLUSH, fsync))
        self.send()
        self._reply(_DONE, self._start_timeout_s, 'flush')

    def close(self, timeout_s: float = 60.0) -> None:
        """Send everything queued, wait until the child has closed the bag; a second call does nothing.

        Raises
        ------
        RecorderError
            If the child failed (its message) or did not finish within ``timeout_s``.
        """
        if self._state == 'closed':
            return
        self._queue((_CLOSE,))
        try:
            self.send()
            written = self._reply(_DONE, timeout_s, 'close the bag')
            if written != self.message_count:
                raise RecorderError(f'bag {self.folder}: the writer process wrote {written} of the '
                                    f'{self.message_count} messages sent')
        finally:
            self._end(timeout_s)

    def __enter__(self) -> BagWriterProcess:
        """Open the bag; see :meth:`open`."""
        self.open()
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 traceback: TracebackType | None) -> None:
        """Close the bag, also when the block raised; see :meth:`close`."""
        self.close()

    def _queue(self, op: tuple[Any, ...]) -> None:
        self._require_open()
        if not self._batch:
            self._batch_since_s = time.monotonic()
        self._batch.append(op)

    def _require_open(self) -> Connection:
        if self._state in ('new', 'closed') or self._conn is None:
            raise RecorderError(f'bag {self.folder} is not open; call open() or use "with"' if self._state == 'new'
                                else f'bag {self.folder} is closed')
        return self._conn

    def _reply(self, expected: str, timeout_s: float, doing: str) -> Any:
        """The child's next reply, if it is ``expected``; RecorderError for a failure, an exit or a timeout."""
        conn = self._require_open()
        try:
            if not conn.poll(timeout_s):
                raise RecorderError(f'bag writer process for {self.folder} did not {doing} within {timeout_s} s')
            code, payload = conn.recv()
        except (EOFError, OSError) as err:
            raise RecorderError(self._ended(f'no reply: {err or "end of file"}')) from err
        if code == _FAILED:
            self._end(1.0)  # the child closes the bag and exits
            raise RecorderError(f'bag writer process for {self.folder}: {payload}')
        if code != expected:
            raise RecorderError(f'bag writer process for {self.folder}: replied {code!r}, expected {expected!r}')
        return payload

    def _ended(self, detail: str) -> str:
        """Message for a child that has gone; the writer is closed."""
        self._end(1.0)
        code = None if self._process is None else self._process.returncode
        return f'bag writer process for {self.folder} has ended (exit code {code}); {detail}'

    def _end(self, timeout_s: float) -> None:
        """Close our end of the pipe and wait for the child (at most ``timeout_s``)."""
        self._state = 'closed'
        if self._conn is not None:
            self._conn.close()
        if self._process is not None:
            try:
                self._process.wait(timeout_s)
            except subprocess.TimeoutExpired:
                pass  # still writing (e.g. a slow disk): it ends by itself at end-of-file


if __name__ == '__main__':
    _serve(Connection(int(sys.argv[1])))
