"""Errors raised by jaw_sim: bad model data, bad configuration, failed physics."""
from __future__ import annotations


class JawSimError(Exception):
    """Base class of every error raised by jaw_sim."""


class ConfigError(JawSimError, ValueError):
    """A configuration value is missing, of the wrong type or out of range.

    The message names the field (dotted path, with the file when known) and the allowed values.
    """


class ModelError(JawSimError, ValueError):
    """Model data (model.json, postures.json) are malformed or inconsistent."""


class SimulationError(JawSimError, RuntimeError):
    """The simulation cannot continue (non-finite state, singular KKT system, bad activations)."""
