"""One error path for every ``jaw-lab`` command: a one-line message and a distinct exit code.

Exit codes (``docs/troubleshooting.md``): :data:`EXIT_OK` 0, :data:`EXIT_FAILED` 1 (a run, a bag or
a report failed), :data:`EXIT_BAD_INPUT` 2 (an argument, a configuration value or an output folder
was refused; argparse uses 2 too), :data:`EXIT_INTERRUPTED` 130 (Ctrl-C, SIGTERM). The project's own
errors and the expected operating-system errors are printed as ``jaw-lab COMMAND: message``
naming the file, field or value; the Python traceback follows only with ``jaw-lab --debug``.
"""
from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
import traceback
from collections.abc import Callable
from typing import Any

from jaw_inverse.errors import InverseError, SettingError
from jaw_sim.errors import ConfigError, JawSimError
from jaw_tasks.core.errors import InputError, TaskError

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130

#: The project's own errors: printed as one line.
PROJECT_ERRORS = (JawSimError, InverseError, TaskError)
#: Those that mean the user's input was refused (exit 2); the others are run failures (exit 1).
INPUT_ERRORS = (ConfigError, SettingError, InputError)


def describe(err: BaseException) -> str:
    """One line for ``err``: an OSError names its file(s) and the reason, others give their message."""
    if is_interrupt(err):
        return 'interrupted (Ctrl-C or SIGTERM)'
    if isinstance(err, OSError) and err.strerror:
        files = ' -> '.join(str(f) for f in (err.filename, err.filename2) if f is not None)
        return f'{files}: {err.strerror}' if files else err.strerror
    return str(err) or type(err).__name__


def one_line(message: str) -> str:
    """``message`` as one line: of a multi-line one (a node's traceback), its first line and its last.

    A traceback's last line names the exception and its message; the first says who reported it.
    """
    lines = [line.strip() for line in message.strip().splitlines() if line.strip()]
    if len(lines) <= 1:
        return lines[0] if lines else ''
    return f'{lines[0]} ... {lines[-1]}'


def exit_code(err: BaseException) -> int:
    """The exit code of a command that ended with ``err``."""
    if is_interrupt(err):
        return EXIT_INTERRUPTED
    return EXIT_BAD_INPUT if isinstance(err, INPUT_ERRORS) else EXIT_FAILED


def is_interrupt(err: BaseException) -> bool:
    """True for Ctrl-C, also when compiled code (numba) turned it into a ``SystemError``."""
    seen: set[int] = set()
    current: BaseException | None = err
    while current is not None and id(current) not in seen:
        if isinstance(current, KeyboardInterrupt):
            return True
        seen.add(id(current))
        current = current.__cause__ or current.__context__
    return False


def report_error(command: str, err: BaseException, *, debug: bool = False, code: int | None = None,
                 message: str | None = None) -> int:
    """Print ``jaw-lab COMMAND: <one line>`` to stderr (and the traceback if ``debug``); return the exit code.

    The line is ``message`` if given, else :func:`describe` of ``err``; the code :func:`exit_code` unless given.
    """
    if debug:
        traceback.print_exception(err, file=sys.stderr)
    print(f'jaw-lab {command}: {describe(err) if message is None else message}', file=sys.stderr)
    return exit_code(err) if code is None else code


def run_guarded(command: str, func: Callable[[argparse.Namespace], int], args: argparse.Namespace) -> int:
    """``func(args)``, with the project's errors, OS errors and interrupts turned into one line + exit code.

    Any other exception is a bug and propagates with its traceback.
    """
    debug = bool(getattr(args, 'debug', False))
    hook = sys.unraisablehook
    sys.unraisablehook = _redeliver_interrupts(hook)
    try:
        return int(func(args))
    except (KeyboardInterrupt, *PROJECT_ERRORS, OSError) as err:
        return report_error(command, err, debug=debug)
    except SystemError as err:  # numba's compiled code interrupted by Ctrl-C
        if not is_interrupt(err):
            raise
        return report_error(command, err, debug=debug)
    finally:
        sys.unraisablehook = hook


def _redeliver_interrupts(hook: Callable[[Any], object]) -> Callable[[Any], None]:
    """An ``unraisablehook`` that re-raises SIGINT when a Ctrl-C was swallowed in a finalizer.

    Python raises Ctrl-C's KeyboardInterrupt wherever the main thread is; inside a ``__del__`` or a
    weakref callback it cannot propagate and would only be printed (a traceback) while the command
    goes on. Sending SIGINT again, from another thread once the finalizer has returned, raises it
    in the command's code, where it stops the command.
    """
    def handle(unraisable: Any) -> None:
        if isinstance(unraisable.exc_value, KeyboardInterrupt):
            threading.Timer(0.01, os.kill, (os.getpid(), signal.SIGINT)).start()
            return
        hook(unraisable)
    return handle
