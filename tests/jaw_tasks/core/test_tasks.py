"""jaw_tasks.core.tasks: the paper tasks and their errors."""
from __future__ import annotations

import numpy as np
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


def test_clench_release_force_rises_holds_and_returns_to_zero_then_the_teeth_separate():
    task = make_task('clench_release')
    assert task.duration_s == pytest.approx(0.9) and task.bite_force_N == PAPER_BITE_FORCE_N['IP']
    forces = [task.bite_target_N(t) for t in (0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.8)]
    assert forces[0] == 0.0 and forces[1] == pytest.approx(12.5) and forces[2] == forces[3] == forces[4] == 25.0
    assert forces[5] == pytest.approx(12.5) and forces[6] == pytest.approx(0.0, abs=1e-12) and forces[7] == 0.0
    assert min(task.bite_target_N(t) for t in np.linspace(0, 0.9, 901)) >= 0.0
    ip, close = posture('IP'), posture('CLOSE')
    assert task.trajectory.pose_at(0.6)[1] == pytest.approx(ip.p_m, abs=1e-15)
    assert task.trajectory.pose_at(0.8)[1] == pytest.approx(close.p_m, abs=1e-15)
    shorter = make_task('clench_release', duration_s=0.45, force_ramp_s=0.05)
    assert shorter.duration_s == pytest.approx(0.35) and shorter.bite_target_N(0.05) == 25.0  # ramps replaced
    with pytest.raises(TaskError, match='bad option'):
        make_task('clench_release', posture='IP')


def test_wide_open_hinges_then_translates_to_wide():
    from jaw_tasks.core.wide_open import wide_posture
    task = make_task('wide_open')
    assert task.duration_s == pytest.approx(0.9) and not task.is_clench and task.start.name == 'CLOSE'
    assert task.trajectory.pose_at(0.4)[1] == pytest.approx(posture('OPEN').p_m, abs=1e-15)
    assert task.trajectory.pose_at(0.8)[1] == pytest.approx(wide_posture(ModelConfig()).p_m, abs=1e-15)
    assert make_task('wide_open', duration_s=1.8).trajectory.pose_at(0.8)[1] == pytest.approx(posture('OPEN').p_m)
