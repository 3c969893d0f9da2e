"""A run configuration whose joints, posterior walls and bite planes push only, in the plant and the inverse.

:func:`one_sided` turns a :class:`~jaw_tasks.core.loop.RunConfig` into the same run with every one-sided
candidate constraint one-sided: the patient's and the controller model's (``joint: unilateral``,
``bite_planes_unilateral``) and the controller's (``unilateral_constraints``; the QP solver daqp, the one
that takes general inequalities). Used by the experiments' extra section and by studies' comparisons.
"""
from __future__ import annotations

import dataclasses

from jaw_inverse.settings import ONE_SIDED_CANDIDATES
from jaw_sim.model import ModelConfig
from jaw_tasks.core.loop import RunConfig


def one_sided_model(model: ModelConfig) -> ModelConfig:
    """``model`` with one-sided joints and posterior walls (``joint: unilateral``) and bite planes."""
    return dataclasses.replace(model, joint='unilateral', bite_planes_unilateral=True)


def one_sided(config: RunConfig) -> RunConfig:
    """``config`` with one-sided constraints in the plant, the controller's model and the controller's QP."""
    controller = dataclasses.replace(config.controller, unilateral_constraints=ONE_SIDED_CANDIDATES, solver='daqp')
    controller_model = None if config.controller_model is None else one_sided_model(config.controller_model)
    return dataclasses.replace(config, model=one_sided_model(config.model), controller=controller,
                               controller_model=controller_model,
                               kernel='fused' if config.kernel == 'compiled' else config.kernel)
