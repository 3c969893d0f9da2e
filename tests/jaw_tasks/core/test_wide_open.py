"""The WIDE posture: on the eminence, the condyle forward and off the posterior wall, a wide incisor opening."""
from __future__ import annotations

import numpy as np
import pytest

from jaw_sim.evaluation import Evaluator
from jaw_sim.model import ModelConfig, build_model
from jaw_sim.rotations import log_so3
from jaw_sim.state import JawState
from jaw_tasks.core.postures import posture
from jaw_tasks.core.wide_open import WIDE_CONDYLE_ADVANCE_M, WIDE_OPENING_RAD, wide_posture


@pytest.mark.parametrize('variant', ['hemi', 'intact'])
def test_wide_condyle_is_on_the_eminence_forward_of_ip_and_off_the_wall(variant):
    config = ModelConfig(variant=variant)
    model = build_model(config)
    wide = wide_posture(config)
    gaps = Evaluator(model).evaluate(JawState.from_pose(wide.R, wide.p_m, model.com_body_m), 1e-3).violation_m
    names = model.constraint_names
    condyle_b = model.body_points_m[model.point_index('right_condyle')]
    moved = wide.point_m(condyle_b) - condyle_b  # IP is the identity pose
    assert abs(gaps[names.index('RTMJ')]) < 1e-12  # on the eminence surface
    assert moved[1] == pytest.approx(-WIDE_CONDYLE_ADVANCE_M, abs=1e-15) and moved[2] < -1e-3  # forward and down it
    assert gaps[names.index('RPOST')] > 4e-3  # clear of the posterior wall
    if variant == 'intact':  # mirror-symmetric: the left condyle too
        assert abs(gaps[names.index('LTMJ')]) < 1e-9 and gaps[names.index('LPOST')] > 4e-3
    np.testing.assert_allclose(log_so3(wide.R), [WIDE_OPENING_RAD, 0.0, 0.0], atol=1e-15)


def test_wide_opens_the_incisor_further_than_open():
    config = ModelConfig()
    model = build_model(config)
    incisor_b = model.body_points_m[model.point_index('lower_incisor')]
    drop = {name: incisor_b[2] - p.point_m(incisor_b)[2] for name, p in
            (('OPEN', posture('OPEN', config)), ('WIDE', wide_posture(config)))}
    assert drop['OPEN'] == pytest.approx(0.0157, abs=5e-4)  # the paper's 20 mm retrusive opening, vertical part
    assert 0.025 < drop['WIDE'] < 0.035
