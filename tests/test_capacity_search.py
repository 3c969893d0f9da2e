"""The capacity search's early-stopping trials give the same verdict as judging the whole run."""
from __future__ import annotations

import numpy as np
import pytest

from jaw_tasks.core.capacity import CapacityCriteria, held_clench, try_clench
from jaw_tasks.core.loop import RunConfig, run_task
from jaw_tasks.core.tasks import make_task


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
