"""The compiled loop's kernel: its stop contract (status, step, untouched row) and steps split over calls."""
from __future__ import annotations

import numpy as np

from jaw_inverse.settings import ControllerConfig
from jaw_sim.rotations import quaternion_xyzw
from jaw_tasks.core.compiled_loop import KERNEL_COLUMNS, PRIVATE_COLUMNS, CompiledLoop
from jaw_tasks.core.loop import Run, RunConfig
from jaw_tasks.core.loop_kernel import LOOP_DONE, LOOP_TARGET, loop_kernel
from jaw_tasks.core.tasks import make_task

N = 40


def loop() -> CompiledLoop:
    task = make_task('clench_dev15', duration_s=N * 1e-3, force_ramp_s=0.02)
    return CompiledLoop(Run(task, RunConfig(kernel='compiled', controller=ControllerConfig(solver='active_set'))), N)


def call(cl: CompiledLoop, start: int, stop: int) -> tuple[int, int, int]:
    return loop_kernel(start, stop, cl.state, cl.sim, cl.ctl, cl.qp, cl._kernel_targets, cl._kernel_rows)


def test_steps_split_over_calls_give_the_rows_of_one_call() -> None:
    whole, split = loop(), loop()
    assert call(whole, 0, N) == (LOOP_DONE, N, 0)
    for i in range(N):
        assert call(split, i, i + 1) == (LOOP_DONE, i + 1, 0)
    for name in KERNEL_COLUMNS:
        if name not in PRIVATE_COLUMNS + ('qp_solve_time_s', 'compute_time_s'):
            assert np.array_equal(split.rows[name], whole.rows[name]), name
    for mine, theirs in zip(split.state, whole.state):
        assert np.array_equal(mine, theirs)
    assert whole.state[4][0] == sum([1e-3] * N)  # the time advanced as the simulator's, t + h per step


def test_a_bad_target_stops_the_kernel_at_its_step_with_the_state_of_that_step() -> None:
    clean, bad = loop(), loop()
    call(clean, 0, N)
    bad.targets.v_m_s[25] = np.nan  # the kernel's target arrays are these
    assert call(bad, 0, N) == (LOOP_TARGET, 25, 0)
    assert np.array_equal(bad.rows['activation'][:25], clean.rows['activation'][:25])
    assert not bad.rows['activation'][25:].any() and not bad.rows['t_s'][25:].any()  # not written
    assert bad.state[4][0] == clean.rows['t_s'][25]  # stopped before stepping: the state is step 25's
    assert np.array_equal(quaternion_xyzw(bad.state[0]), clean.rows['quaternion'][25])
    assert np.array_equal(bad.state[2], clean.rows['twist'][25, :3])
