"""jaw_tasks.study.postures: grid postures keep the condyle on its joint and pass through DEV10 and DEV15."""
from __future__ import annotations

import numpy as np

from jaw_sim.model import build_model


def test_grid_postures_keep_the_condyle_on_its_joint_and_pass_through_dev10_dev15():
    from jaw_sim.evaluation import Evaluator
    from jaw_sim.model import ModelConfig
    from jaw_tasks.core.postures import posture
    from jaw_tasks.study.postures import bolus_offset_m, grid_posture

    for name, deviation in (('DEV10', 10.0), ('DEV15', 15.0), ('IP', 0.0)):
        grid, data = grid_posture(0.0, deviation), posture(name)
        assert np.allclose(grid.R, data.R, atol=1e-12, rtol=0) and np.allclose(grid.p_m, data.p_m, atol=1e-12, rtol=0)
    for opening, deviation in ((0.0, 5.0), (8.0, 0.0), (12.0, -6.0), (20.0, 15.0)):
        pose = grid_posture(opening, deviation)
        model = build_model(ModelConfig(bite_planes=('RBITE',), bite_plane_offset_m=bolus_offset_m(opening, deviation)))
        ev = Evaluator(model).evaluate(pose.state(model), 1e-3)
        assert np.abs(ev.violation_m).max() < 1e-12, (opening, deviation)  # TMJ, posterior wall, bite plane (bolus)
        incisor = model.body_points_m[model.point_index('lower_incisor')]
        moved_m = np.linalg.norm(pose.point_m(incisor) - incisor)
        assert moved_m >= 1e-3 * max(opening, abs(deviation)) - 1e-12
        assert np.sign(pose.point_m(incisor)[0] - incisor[0]) == np.sign(deviation)  # + = to the left
