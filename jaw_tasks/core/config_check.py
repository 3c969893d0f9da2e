"""A run configuration checked completely before anything runs: the models built, the controller set up.

:class:`~jaw_tasks.core.loop.RunConfig` checks each value's range when it is made; what depends
on the model (a muscle named in ``controller.bounds`` that the controller's model does not have)
is only found when the controller is built. :func:`check_run_config` builds the patient's and the
controller's models and the controller, as every node and worker will, so that a command refuses
such a configuration before its first run (``jaw-lab run``, ``experiments``, ``stream``, every
run of a ``study``) instead of failing inside a node process.
"""
from __future__ import annotations

import json
from dataclasses import asdict
from typing import Any

from jaw_inverse.errors import ControllerConfigError
from jaw_inverse.extended import make_controller
from jaw_sim.model import JawModel, build_model
from jaw_sim.model_config import ModelConfig
from jaw_tasks.core.errors import InputError
from jaw_tasks.core.loop import RunConfig

_models: dict[str, JawModel] = {}


def check_run_config(config: RunConfig, where: str = 'config') -> None:
    """Build the models and the controller of ``config``; refuse it if the controller cannot be set up.

    Parameters
    ----------
    config : RunConfig
        The configuration.
    where : str
        Where it came from (a file, a study run), for the message.

    Raises
    ------
    InputError
        The controller refuses a setting (e.g. ``controller.bounds`` names a muscle its model lacks).
    """
    _model(config.model)  # ConfigError naming the field if the patient cannot be built
    model = _model(config.controller_model or config.model)
    try:
        make_controller(model, config.h_s, config.controller, fused=False)  # as the run will build it
    except ControllerConfigError as err:
        raise InputError(f'{where}: controller.{err}') from None


def _model(config: ModelConfig) -> JawModel:
    """The model of ``config``, built once per distinct configuration."""
    key = json.dumps(asdict(config), sort_keys=True, default=_plain)
    if key not in _models:
        _models[key] = build_model(config)
    return _models[key]


def _plain(value: Any) -> Any:
    return list(value) if isinstance(value, (tuple, set, frozenset)) else str(value)
