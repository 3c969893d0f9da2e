"""The compiled target sampler against the task's own ``target`` called per step: the same targets bit for bit."""
from __future__ import annotations

import numpy as np
import pytest

from jaw_inverse.settings import ControllerConfig
from jaw_tasks.core.compiled_loop import _sample_by_calls, _sample_compiled
from jaw_tasks.core.loop import Run, RunConfig
from jaw_tasks.core.tasks import TASKS, Task, make_task
from jaw_tasks.core.trajectories import PoseTrajectory

#: The tasks the compiled sampler computes (a plain Task on one quintic leg); the others are sampled by calls.
PLAIN_TASKS = sorted(n for n in TASKS if type(make_task(n)) is Task and type(make_task(n).trajectory) is PoseTrajectory)


@pytest.mark.parametrize('task_name', PLAIN_TASKS)
def test_compiled_sampler_gives_the_task_targets_bit_for_bit(task_name: str) -> None:
    task = make_task(task_name, bite_force_N=80.0, force_ramp_s=0.15) if task_name.startswith('clench') \
        else make_task(task_name)
    run = Run(task, RunConfig(kernel='compiled', controller=ControllerConfig(solver='active_set')))
    n = task.n_steps(run.config.h_s)
    compiled, by_calls = _sample_compiled(run, n), _sample_by_calls(run, n)
    for name in ('times', 'R', 'p_m', 'v_m_s', 'omega_rad_s', 'force_rows', 'force_N'):
        assert np.array_equal(getattr(compiled, name), getattr(by_calls, name)), name
    assert set(compiled.columns) == set(by_calls.columns)
    for name, column in by_calls.columns.items():
        assert np.array_equal(compiled.columns[name], column), name
    # Not a constant: the targets move or ramp, and the times are the simulator's (t + h per step).
    assert np.ptp(compiled.p_m, axis=0).max() > 1e-3 or np.ptp(compiled.force_N) > 50.0
    t = 0.0
    for i in range(n):
        assert compiled.times[i] == t
        t += run.config.h_s
    # Each step's target is the one Task.target gives at that time.
    for i in (0, n // 3, n - 1):
        target = task.target(float(compiled.times[i]), run.config.h_s)
        assert target.frame is not None
        assert np.array_equal(target.frame.omega_rad_s, compiled.omega_rad_s[i])

