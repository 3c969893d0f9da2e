"""The WIDE posture: a wide opening whose condyle has slid forward down the eminence, off the posterior wall.

The paper's OPEN is a retrusive hinge opening (20 mm at the incisor): the condyle stays against the
posterior wall. A wide opening also translates the condyle forward (Hannam et al. 2008: the intact
jaw's condyle leaves the back of the fossa early in a wide opening). WIDE is stated, not recorded:
the jaw rotated about the skull's lateral axis by :data:`WIDE_OPENING_RAD` (OPEN: 0.209 rad) with the
right condyle :data:`WIDE_CONDYLE_ADVANCE_M` forward of its IP position and on the eminence surface
(the RTMJ constraint's gap is zero), found by a 1-D root search of that gap.
"""
from __future__ import annotations

import dataclasses
from functools import lru_cache

import numpy as np
from scipy.optimize import brentq

from jaw_sim.evaluation import Evaluator
from jaw_sim.model import ModelConfig, build_model
from jaw_sim.rotations import exp_so3
from jaw_sim.state import JawState
from jaw_tasks.core.postures import Posture

#: Opening rotation of WIDE about the skull +x axis, rad (about 34 mm at the incisor with the advance).
WIDE_OPENING_RAD = 0.35
#: Forward (skull -y) advance of the right condyle from IP, m; the eminence rows span 12 mm.
WIDE_CONDYLE_ADVANCE_M = 0.008
#: Largest vertical shift searched for the condyle to meet the eminence, m.
_SEARCH_M = 0.01


@lru_cache(maxsize=8)
def wide_posture(model_config: ModelConfig) -> Posture:
    """WIDE for the model ``model_config`` (module docstring); the condyle is on the RTMJ surface to 1e-12 m."""
    model = build_model(dataclasses.replace(model_config, bite_planes=()))
    evaluator = Evaluator(model)
    condyle_b = model.body_points_m[model.point_index('right_condyle')]
    rtmj = model.constraint_names.index('RTMJ')
    R = exp_so3(np.array([WIDE_OPENING_RAD, 0.0, 0.0]))
    ahead = condyle_b + np.array([0.0, -WIDE_CONDYLE_ADVANCE_M, 0.0])  # IP is the identity pose

    def origin(dz_m: float) -> np.ndarray:
        return ahead + np.array([0.0, 0.0, dz_m]) - R @ condyle_b

    def gap_m(dz_m: float) -> float:
        state = JawState.from_pose(R, origin(dz_m), model.com_body_m)
        return float(evaluator.evaluate(state, 1e-3).violation_m[rtmj])

    dz = brentq(gap_m, -_SEARCH_M, _SEARCH_M, xtol=1e-14)
    return Posture('WIDE', R, origin(dz))
