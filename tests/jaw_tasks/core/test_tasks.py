"""jaw_tasks.core.tasks: the paper tasks and their errors."""
from __future__ import annotations

import pytest

from jaw_sim.model import ModelConfig
from jaw_tasks.core.errors import TaskError
from jaw_tasks.core.postures import POSTURES, posture
from jaw_tasks.core.tasks import PAPER_BITE_FORCE_N, make_task


def test_tasks_and_their_errors():
    clench = make_task('clench_dev10')
    assert clench.bite_force_N == PAPER_BITE_FORCE_N['DEV10'] and clench.is_clench
    assert clench.model_config(ModelConfig()).bite_planes == ('RBITE',)
    assert clench.bite_target_N(0.0) == 0.0 and clench.bite_target_N(clench.force_ramp_s) == clench.bite_force_N
    move = make_task('rest_to_open')
    assert move.n_steps(1e-3) == 500 and not move.is_clench
    assert set(POSTURES) == {'IP', 'OPEN', 'CLOSE', 'DEV15', 'DEV10', 'REST'}
    with pytest.raises(TaskError, match=r"task: unknown 'chew'; known tasks are \["):
        make_task('chew')
    with pytest.raises(TaskError, match=r"posture: unknown 'WIDE'"):
        posture('WIDE')
    with pytest.raises(TaskError, match=r"task 'rest_to_open': bad option"):
        make_task('rest_to_open', bite_force_N=3.0)
