"""A stop stops the graph: the plausibility monitor stops the controller, the simulator stops at that state.

The stream: the incisor moving down from REST with a growing speed (z = -a t^2, 50 Hz CSV), and
an incisor-speed limit it passes mid-run, so the monitor stops the run after some steps. Checked
in the bag: the controller's ERROR names the limit and is stamped with the state it stopped at;
the simulator's final diagnostics say ``stopped`` at that very time, and no step from a later
state was taken. Lock-step through ``jaw-lab stream`` (exit 1, summary.json and the bag say
incomplete, why and when); real time with a long ``realtime_wait_s`` in one process and in
processes (a 1 s ``realtime_wait_s``, the longest allowed: no step is held, whatever the load).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from jaw_sim.model import build_model
from jaw_sim.rotations import quaternion_xyzw
from jaw_tasks.analysis.run_ending import run_ending
from jaw_tasks.app.cli import main
from jaw_tasks.bag.reader import read_bag
from jaw_tasks.bag.status import incomplete_reason
from jaw_tasks.core.postures import posture
from jaw_tasks.wire import messages as m
from jaw_tasks.wire.diagnostics import ERROR, diagnostics_from_cdr

#: The incisor's speed passes it at t = LIMIT / (2 A) = 0.15 s.
SPEED_LIMIT_M_S = 0.015
A_M_S2 = 0.05


def _accelerating_csv(path: Path, duration_s: float = 0.3) -> Path:
    model = build_model()
    incisor_b = model.body_points_m[model.point_index('lower_incisor')]
    rest = posture('REST')
    rows = []
    for t in np.arange(0.0, duration_s + 1e-9, 0.02):
        x = (rest.R @ incisor_b + rest.p_m - [0.0, 0.0, A_M_S2 * t * t]) * 1e3
        rows.append(','.join([f'{t:.2f}', *(repr(float(v)) for v in (*x, *quaternion_xyzw(rest.R)))]))
    path.write_text('# point: lower_incisor\ntime_s,x_mm,y_mm,z_mm,qx,qy,qz,qw\n' + '\n'.join(rows) + '\n')
    return path


def _check_stopped_at_the_controllers_stop(bag: Path) -> float:
    """The bag: the controller's ERROR, the simulator stopped at its stamp, no step from a later state; its time."""
    contents = read_bag(bag)
    errors = [d for d in (diagnostics_from_cdr(r.data) for r in contents.records[m.DIAGNOSTICS]) if d.level == ERROR]
    assert len(errors) == 1 and 'max_incisor_speed_m_s' in errors[0].message
    ending = run_ending(contents)
    stop_s = errors[0].t_ns * 1e-9
    assert ending.ending == 'stopped' and ending.stopped_at_s == pytest.approx(stop_s, abs=1e-12)
    assert 'the controller stopped' in ending.reason and 'max_incisor_speed_m_s' in ending.controller_stop
    steps = [m.cdr_stamp_ns('sensor_msgs/msg/JointState', r.data) * 1e-9 for r in contents.records[m.MUSCLES]]
    assert steps and max(steps) < stop_s - 1e-12 and ending.steps == len(steps)  # the step from stop_s never ran
    assert 0.05 < stop_s < 0.3  # mid-run: the limit is passed at 0.15 s of the stream
    return stop_s


@pytest.mark.ros
def test_a_monitor_stop_in_lock_step_stops_the_simulator_and_is_reported(tmp_path: Path) -> None:
    csv = _accelerating_csv(tmp_path / 'accelerating.csv')
    out = tmp_path / 'run'
    assert main(['stream', str(csv), '--out', str(out), '--monitor-limit',
                 f'max_incisor_speed_m_s={SPEED_LIMIT_M_S}']) == 1
    stop_s = _check_stopped_at_the_controllers_stop(out / 'bag')
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['status'] == 'incomplete' and summary['ending'] == 'stopped'
    assert summary['stopped_at_s'] == pytest.approx(stop_s) and 'max_incisor_speed_m_s' in summary['reason']
    assert summary['late_steps'] == 0 and summary['states_answered'] == summary['steps']  # each but the last
    assert incomplete_reason(out / 'bag') == summary['reason']  # what `jaw-lab report` shows
    assert summary['reason'].startswith(f'stopped at t = {stop_s:.6f} s: ')


@pytest.mark.ros
@pytest.mark.parametrize('processes', [False, True], ids=['one_process', 'processes'])
def test_a_monitor_stop_in_real_time_stops_the_simulator_at_that_state(tmp_path: Path, processes: bool) -> None:
    from jaw_tasks.ros.stream_graph import run_stream_graph

    csv = _accelerating_csv(tmp_path / 'accelerating.csv')
    run = run_stream_graph(csv, tmp_path / 'run', realtime=True, processes=processes, realtime_wait_s=1.0,
                           monitor_limits={'max_incisor_speed_m_s': SPEED_LIMIT_M_S})
    assert run.exit_status == 1 and run.late_steps == 0
    _check_stopped_at_the_controllers_stop(run.bag_path)
    assert 'max_incisor_speed_m_s' in incomplete_reason(run.bag_path)
