"""jaw_tasks.validation.explanations: the hinge-and-slide fit recovers our own condyle slide."""
from __future__ import annotations

import numpy as np
import pytest


def test_hinge_and_slide_recovers_our_condyle_slide():
    """The split used to explain incisorForce, checked on our own run, where the condyle is recorded."""
    from jaw_sim.loads import PointLoad
    from jaw_sim.model import build_model
    from jaw_tasks.validation.explanations import hinge_and_slide
    from jaw_tasks.validation.setups import JAW_DEMO, run_forward
    model = build_model(JAW_DEMO)
    incisor, condyle = model.body_points_m[0], model.body_points_m[1]
    run = run_forward(model, 0.6, 1e-3, np.stack([incisor, condyle]),
                      loads=lambda t: [PointLoad(incisor, np.array([0.0, 0.0, -2.0]))])
    d_incisor = 1e3 * (run.points_m[-1, 0] - incisor)
    d_condyle = 1e3 * (run.points_m[-1, 1] - condyle)
    angle, slide = hinge_and_slide(d_incisor[1:])
    assert np.linalg.norm(d_condyle) > 0.5 and angle > 5.0
    assert slide == pytest.approx(np.linalg.norm(d_condyle), abs=1e-3)
