"""The hemi model and posture states shared by the jaw_sim tests."""
from __future__ import annotations

import numpy as np

from jaw_sim.model import build_model, posture_data
from jaw_sim.state import JawState

HEMI = build_model()


def posture_state(name: str, model=HEMI, twist=None) -> JawState:
    """State at a posture of postures.json, at rest or with the given twist."""
    p = posture_data()[name]
    state = JawState.from_pose(np.array(p['R']), np.array(p['p_m']), model.com_body_m)
    return state if twist is None else state.with_twist(np.asarray(twist))
