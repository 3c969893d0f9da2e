"""jaw_tasks.wire.messages: the raw-CDR decoders raise only the project's errors on any bytes (hypothesis)."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given

from jaw_tasks.core.errors import TaskError
from jaw_tasks.wire import messages as m
from jaw_tasks.wire.diagnostics import diagnostics_from_cdr
from tests.support.fuzz_cases import FUZZ, MESSAGES, NAMES

DECODERS = {
    'pose_from_cdr': m.pose_from_cdr,
    'joint_state_from_cdr': m.joint_state_from_cdr,
    'forces_from_cdr': lambda d: m.forces_from_cdr(d, ('RBITE',)),
    'activations_from_cdr': lambda d: m.activations_from_cdr(d, NAMES),
    'state_from_cdr': lambda d: m.state_from_cdr(d, np.zeros(3)),
    'diagnostics_from_cdr': diagnostics_from_cdr,
    'cdr_stamp_ns': lambda d: m.cdr_stamp_ns('geometry_msgs/msg/PoseStamped', d),
}


def _only_project_errors(decode, data: bytes) -> None:
    try:
        decode(data)
    except TaskError:
        pass


@pytest.mark.parametrize('name', sorted(DECODERS))
@FUZZ
@given(data=MESSAGES)
def test_decoders_raise_only_the_projects_errors(name: str, data: bytes) -> None:
    _only_project_errors(DECODERS[name], data)
