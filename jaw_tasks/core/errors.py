"""Errors raised by the jaw_tasks package.

Every error the package raises on purpose derives from :class:`TaskError`, so
callers can catch the whole package with one ``except``. Third-party errors are
re-raised as one of these, chained with ``from err``.
"""

from __future__ import annotations

__all__ = ['BagError', 'GraphError', 'InputError', 'RecorderError', 'TaskError']


class TaskError(Exception):
    """Base class of every error raised by jaw_tasks."""


class RecorderError(TaskError):
    """A bag writer was misused or given input it cannot record.

    Examples: writing before ``open()`` or after ``close()``, a bag folder that
    exists already, a topic added twice with a different type, a message type
    whose definition is not installed.
    """


class BagError(TaskError):
    """A bag cannot be read.

    The message names the file and says what is wrong with it, for example
    ``run_0.mcap: truncated after 1234 bytes (last complete chunk at t=0.213 s)``.
    """


class GraphError(TaskError):
    """The ROS graph cannot be started or did not run to its end (a node failed or timed out)."""


class InputError(TaskError):
    """The user's input is refused: an argument, an option's value or an output folder.

    The message names the field or file and what is allowed, e.g.
    ``duration_s: 0.0001 s is shorter than one step (h_s = 0.001 s)``.
    """
