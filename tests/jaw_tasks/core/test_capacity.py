"""jaw_tasks.core.capacity: the bite-force capacity search (brackets, bisects, early-stopping verdicts)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from jaw_tasks.core import capacity
from jaw_tasks.core.capacity import CapacityCriteria, Trial, held_clench, try_clench
from jaw_tasks.core.errors import TaskError
from jaw_tasks.core.loop import RunConfig, run_task
from jaw_tasks.core.tasks import MAX_BITE_FORCE_N, make_task
from tests.support.report_cases import LibraryRun


@pytest.mark.parametrize('task_name, forces_N', [('clench_dev15', (120.0, 193.75, 194.72, 260.0)),
                                                 ('clench_ip', (200.0, 265.6, 266.6, 400.0))])
def test_early_stopping_trial_has_the_verdict_of_the_whole_run(task_name, forces_N):
    config, criteria = RunConfig(), CapacityCriteria()
    verdicts = []
    for force in forces_N:
        task = make_task(task_name, bite_force_N=force)
        series = run_task(task, config)
        whole, _ = held_clench(series, force, task.force_ramp_s - 0.5 * config.h_s, criteria)
        trial = try_clench(task_name, force, config, criteria)
        assert trial.held == whole, (task_name, force, trial.reason)
        assert (trial.series is not None) == whole
        if whole:  # a held trial carries its whole run, row for row the library run's
            for name in ('activation', 'p_m', 'constraint_force_N', 'muscle_tension_N'):
                assert np.array_equal(trial.series[name], series[name]), name
        verdicts.append(whole)
    assert verdicts[0] and not verdicts[-1]  # the forces straddle the capacity: both verdicts are exercised


def test_estimated_search_gives_the_bisection_answer_to_1_N_in_fewer_trials():
    from jaw_tasks.core.capacity import find_capacity

    lo, hi = 124.0, 248.0  # held / not held at DEV15 (the paper's target and twice it)
    assert try_clench('clench_dev15', lo).held and not try_clench('clench_dev15', hi).held
    while hi - lo > 1.0:
        middle = 0.5 * (lo + hi)
        lo, hi = (middle, hi) if try_clench('clench_dev15', middle).held else (lo, middle)
    found = find_capacity('clench_dev15')
    assert abs(found.capacity_N - lo) <= 1.0 and found.capacity_N < found.limit_N <= found.capacity_N + 1.0
    assert len(found.trials) <= 5 and any(t.achieved_N > 0 for t in found.trials)


@pytest.mark.parametrize('limit_N', [150.3, 5000.0, 0.5])
def test_capacity_search_brackets_then_bisects(monkeypatch: pytest.MonkeyPatch, limit_N: float) -> None:
    def fake(task_name: str, force_N: float, config=None, criteria=None, **task_options) -> Trial:
        return Trial(force_N, force_N <= limit_N, '' if force_N <= limit_N else 'too much')

    monkeypatch.setattr(capacity, 'try_clench', fake)
    found = capacity.find_capacity('clench_dev15', criteria=CapacityCriteria(resolution_N=1.0))
    assert found.trials[0].bite_force_N == 124.0  # starts at the paper's target
    if limit_N > MAX_BITE_FORCE_N:  # everything holds: capped
        assert (found.capacity_N, found.limit_N) == (MAX_BITE_FORCE_N, math.inf)
    elif limit_N < capacity.MIN_FORCE_N:  # nothing holds
        assert (found.capacity_N, found.limit_N) == (0.0, capacity.MIN_FORCE_N)
    else:
        assert found.capacity_N <= limit_N < found.limit_N <= found.capacity_N + 1.0


def test_capacity_refuses_a_movement() -> None:
    with pytest.raises(TaskError, match="'open_to_close' is not a clench"):
        capacity.find_capacity('open_to_close')


def test_held_clench_judges_force_error_and_qp(runs: dict[str, LibraryRun]) -> None:
    run = runs['clench_dev15']
    hold = run.task.force_ramp_s - 0.5e-3
    assert capacity.held_clench(run.series, run.task.bite_force_N, hold) == (True, '')
    held, reason = capacity.held_clench(run.series, 1.05 * run.task.bite_force_N, hold)
    assert not held and 'bite force off by' in reason
    assert capacity.try_clench('clench_ip', 900.0).held is False
