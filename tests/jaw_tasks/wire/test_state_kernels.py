"""jaw_tasks.wire.state_kernels: the compiled state codec gives the Python path's bytes and states bit for bit."""
from __future__ import annotations

import numpy as np

from jaw_sim.fused import FusedSimulator
from jaw_sim.model import build_model
from jaw_sim.rotations import matrix_from_quaternion_xyzw, quaternion_xyzw
from jaw_sim.state import JawState
from jaw_tasks.wire import messages as m
from jaw_tasks.wire.cdr import CdrReader


def _states() -> list[JawState]:
    """States of a moving jaw: 40 steps of random activations from IP."""
    model = build_model()
    sim = FusedSimulator(model, 1e-3)
    rng = np.random.default_rng(5)
    states = []
    for _ in range(40):
        sim.step(rng.uniform(0.0, 1.0, model.n_activations))
        states.append(sim.state)
    return states


def test_state_messages_are_the_python_arithmetic_bit_for_bit() -> None:
    com_b = build_model().com_body_m
    states = _states()
    assert np.linalg.norm(states[-1].omega_rad_s) > 1e-3  # the jaw moves: rotations and twists are not trivial
    for k, state in enumerate(states):
        t_ns = 1_000_000 * (k + 1)
        data = m.odometry_cdr(state, com_b, t_ns)
        p = state.com_m - state.R @ com_b
        expected = m._odometry_layout().pack(t_ns, [*p.tolist(), *quaternion_xyzw(state.R).tolist()],
                                             [*state.v_m_s.tolist(), *state.omega_rad_s.tolist()])
        assert data == expected
        # decoded as the general reader and numpy would decode it
        r = CdrReader(data)
        assert r.time() == t_ns and r.string() == 'skull' and r.string() == 'jaw'
        pose = r.doubles(7)
        r.skip_doubles(36)
        twist = r.doubles(6)
        R = matrix_from_quaternion_xyzw(pose[3:])
        t_decoded, decoded = m.state_from_cdr(data, com_b)
        assert t_decoded == t_ns and decoded.t_s == t_ns * 1e-9
        assert np.array_equal(decoded.R, R) and np.array_equal(decoded.com_m, pose[:3] + R @ com_b)
        assert np.array_equal(decoded.v_m_s, twist[:3]) and np.array_equal(decoded.omega_rad_s, twist[3:])
        # and it is the state the library loop's controller sees (JawState.as_received)
        assert np.abs(decoded.R - state.as_received(com_b).R).max() == 0.0
