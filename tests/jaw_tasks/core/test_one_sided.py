"""one_sided(config): every candidate constraint one-sided in the plant, the controller's model and the QP."""
from __future__ import annotations

import dataclasses

from jaw_inverse.settings import ONE_SIDED_CANDIDATES, ControllerConfig
from jaw_sim.model import ModelConfig, build_model
from jaw_tasks.core.loop import Run, RunConfig
from jaw_tasks.core.one_sided import one_sided
from jaw_tasks.core.tasks import make_task


def test_plant_controller_model_and_qp_are_one_sided():
    base = RunConfig(kernel='compiled', controller=ControllerConfig(solver='active_set', w_l2=0.2),
                     controller_model=ModelConfig(scar_stiffness_N_per_m=300.0))
    config = one_sided(base)
    assert config.controller.unilateral_constraints == ONE_SIDED_CANDIDATES and config.controller.solver == 'daqp'
    assert config.controller.w_l2 == 0.2 and config.kernel == 'fused'  # the rest as given
    assert config.controller_model == dataclasses.replace(base.controller_model, joint='unilateral',
                                                          bite_planes_unilateral=True)
    run = Run(make_task('clench_ip', config.model), config)
    model = build_model(make_task('clench_ip').model_config(config.model))
    assert all(c.unilateral for c in model.constraints)
    assert list(run.controller.one_sided) == [True, True, True]  # type: ignore[attr-defined]
