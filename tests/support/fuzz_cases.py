"""Valid messages and fuzzing strategies shared by the decoder and target-guard tests."""
from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

from jaw_tasks.wire import messages as m
from jaw_tasks.wire.diagnostics import diagnostics_cdr

NAMES = ('RBITE', 'LTM', 'RTM')


EYE = np.eye(3)


VALID = {
    'pose': m.pose_cdr(EYE, np.array([0.01, -0.02, 0.03]), 1_000_000),
    'joint': m.joint_state_cdr(list(NAMES), 2_000_000, [1.0, 2.0, 3.0], [0.0] * 3, [4.0, 5.0, 6.0]),
    'forces': m.forces_cdr({'RBITE': 12.5}, 3_000_000),
    'diagnostics': diagnostics_cdr('x', 0, 'optimal', 4_000_000, {'held': 0, 'qp_iterations': 3}),
    'clock': m.clock_cdr(5_000_000),
}


FUZZ = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@st.composite
def mutated(draw: st.DrawFn) -> bytes:
    """A valid message with some bytes changed, cut off or extended."""
    data = bytearray(draw(st.sampled_from(sorted(VALID.values()))))
    for _ in range(draw(st.integers(1, 6))):
        data[draw(st.integers(0, len(data) - 1))] = draw(st.integers(0, 255))
    cut = draw(st.integers(0, len(data)))
    return bytes(data[:cut] if draw(st.booleans()) else data + draw(st.binary(max_size=16)))


MESSAGES = st.one_of(st.binary(max_size=200), st.binary(max_size=12).map(lambda b: b'\x00\x01\x00\x00' + b), mutated())
