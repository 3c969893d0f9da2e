"""``/jaw/state`` (nav_msgs/Odometry) values to and from a :class:`~jaw_sim.state.JawState`, compiled.

The simulator node encodes and the controller node decodes one state message per step. In Python
each took a chain of small numpy operations and two compiled rotation calls (measured in one run,
loaded machine: encoding 13 µs, decoding 18 µs); here each is one compiled call on the message's
doubles, with the same arithmetic (the same quaternion kernels of :mod:`jaw_sim.so3_kernels`, the
same BLAS products), so the bytes and states are the Python path's bit for bit
(``tests/jaw_tasks/wire/test_state_kernels.py``; ``bench/bench_cdr.py`` prints both).

The message's doubles from the pose onwards are one block of :data:`ODOMETRY_DOUBLES`: position (3),
orientation (x, y, z, w), the pose covariance (36, zeros), linear and angular velocity (3 + 3).
"""
from __future__ import annotations

import numpy as np

from jaw_sim.so3_kernels import jit, matrix_from_quaternion, quaternion_from_matrix

#: Doubles from the pose's position to the twist's angular velocity in an Odometry message.
ODOMETRY_DOUBLES = 7 + 36 + 6
#: Offset of the twist in that block (after the pose and its covariance).
TWIST_AT = 7 + 36

# Kernels (@jit) are typed by numba from their arguments at compile time, as in jaw_sim.kernels: their
# signatures carry `type: ignore[no-untyped-def]`; jaw_tasks.wire.messages carries the annotated API.


@jit
def odometry_values(R, com, v, w, com_body):  # type: ignore[no-untyped-def]
    """The pose (body origin ``com - R com_body``, quaternion) and the twist of a state: 13 doubles."""
    out = np.empty(13)
    out[:3] = com - R @ com_body
    out[3:7] = quaternion_from_matrix(R)
    out[7:10] = v
    out[10:13] = w
    return out


@jit
def state_of_values(block, com_body):  # type: ignore[no-untyped-def]
    """``(R, com, v, w)`` of an Odometry block (:data:`ODOMETRY_DOUBLES` doubles; ``com = p + R com_body``)."""
    R = matrix_from_quaternion(block[3:7].copy())
    com = block[:3] + R @ com_body
    return R, com, block[TWIST_AT:TWIST_AT + 3].copy(), block[TWIST_AT + 3:TWIST_AT + 6].copy()
