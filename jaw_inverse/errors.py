"""Errors raised by jaw_inverse: bad QP data, unknown solvers or settings, failed solves.

Every error the package raises on purpose derives from :class:`InverseError`. Backend
(daqp, osqp, LAPACK) errors are re-raised as one of these, chained with ``from err``, so
they do not leak through the solver abstraction.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from jaw_sim.errors import ConfigError

if TYPE_CHECKING:
    from jaw_inverse.qp.problem import Solution

__all__ = ['ControllerConfigError', 'InverseError', 'ProblemError', 'SettingError', 'SolverError',
           'SolverNotFound', 'TargetError']


class InverseError(Exception):
    """Base class of every error raised by jaw_inverse."""


class ProblemError(InverseError, ValueError):
    """QP data are malformed.

    The message names the field and what is allowed, then what was found, e.g.
    ``P must be symmetric positive definite (n x n, finite); got NaN at [3, 4]``.
    """


class SettingError(InverseError, ValueError):
    """A solver setting is unknown or has an invalid value; the message lists the allowed names."""


class SolverNotFound(InverseError, KeyError):  # noqa: N818 - public name, kept
    """No solver of that name; the message lists the available names."""

    def __str__(self) -> str:
        """Return the message itself (``KeyError`` would show its repr)."""
        return str(self.args[0]) if self.args else ''


class SolverError(InverseError):
    """A solve failed; :attr:`solution` holds what the solver returned (status, x, residuals).

    Parameters
    ----------
    message : str
        What failed, naming the solver and its status.
    solution : Solution
        The failed solution, for diagnosis (never to be used as a control).
    """

    def __init__(self, message: str, solution: Solution) -> None:
        super().__init__(message)
        self.solution = solution


class TargetError(InverseError, ValueError):
    """A movement or force target is malformed, non-finite, out of range or names nothing known."""


class ControllerConfigError(InverseError, ConfigError):
    """A controller setting is out of range or names an unknown muscle; the message says which."""
