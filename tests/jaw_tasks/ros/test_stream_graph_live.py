"""A live tracker driver (a separate process) drives the real-time graph through ``mocap_source``."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from jaw_inverse.settings import ControllerConfig
from jaw_sim.rotations import quaternion_xyzw
from jaw_tasks.bag.reader import read_bag
from jaw_tasks.core.loop import RunConfig
from jaw_tasks.core.postures import posture
from jaw_tasks.core.tracking import RigidTransform, body_in_rigid_body, compose
from jaw_tasks.ros.graph import node_environment
from jaw_tasks.ros.stream_graph import run_live_graph
from jaw_tasks.wire import messages as m
from jaw_tasks.wire.diagnostics import WARN, diagnostics_from_cdr
from tests.support.paths import REPO_ROOT

TRACKER_TO_SKULL = RigidTransform(Rotation.from_rotvec([0.2, -1.0, 0.4]).as_matrix(), np.array([0.3, -0.1, 0.9]))


SPLINT_IN_BODY = RigidTransform(Rotation.from_rotvec([0.0, 0.3, 0.1]).as_matrix(), np.array([0.0, -0.09, 0.02]))


def _seven(t: RigidTransform) -> list[float]:
    return [*t.p_m.tolist(), *quaternion_xyzw(t.R).tolist()]


@pytest.mark.ros
@pytest.mark.slow
def test_live_driver_with_jitter_drops_and_latency_is_tracked_in_real_time(tmp_path: Path) -> None:
    """100 Hz, +-2 ms jitter, 5 % dropped, 20 ms latency, tracker frame; h = 10 ms, 1.5 s of sim time;
    extrapolation up to 0.1 s past the newest sample, chase time 30 ms.

    The registration of the driver's rigid body comes from the static pose it reports at IP.
    Bounds hold on a 3x slower machine: at ~1 ms of compute per 10 ms step the graph has 10x headroom
    (measured with a load average of 9-12 on 2 cores: 0 late steps).
    """
    ip = posture('IP')
    skull_to_tracker = RigidTransform(TRACKER_TO_SKULL.R.T, -TRACKER_TO_SKULL.R.T @ TRACKER_TO_SKULL.p_m)
    static = compose(skull_to_tracker, compose(RigidTransform(ip.R, ip.p_m), SPLINT_IN_BODY))  # the static trial
    registration = body_in_rigid_body(static, ip.R, ip.p_m, TRACKER_TO_SKULL)
    driver = subprocess.Popen(
        [sys.executable, '-P', str(REPO_ROOT / 'tests' / 'support' / 'mocap_driver.py'), '--topic', '/tracker/jaw/pose',
         '--seconds', '60', '--tracker-to-skull', *map(str, _seven(TRACKER_TO_SKULL)),
         '--splint-in-body', *map(str, _seven(SPLINT_IN_BODY))], env=node_environment(), stdout=subprocess.PIPE)
    try:
        config = RunConfig(h_s=0.01, controller=ControllerConfig(chase_time_s=0.03))  # chase ~ 3 sample intervals
        run = run_live_graph('/tracker/jaw/pose', tmp_path / 'live', 1.5, config,
                             tracker_to_skull=tuple(_seven(TRACKER_TO_SKULL)),
                             body_in_rigid_body=tuple(_seven(registration)), horizon_s=0.1)
    finally:
        driver.terminate()
        driver.wait(timeout=10)
    assert run.errors == () and run.steps == 150
    assert run.late_steps < 0.3 * run.steps
    # ~150 samples in 1.5 s at 100 Hz less 5 % (and those relayed while the graph started)
    assert run.sent > 80
    ages = np.array(run.relayed_ages_s)
    assert 0.019 < np.median(ages) < 0.06  # the driver's 20 ms latency, measured on arrival
    # as the controller saw it, per answer (the last states may go unanswered when the run stops); measured 22-29 ms
    assert len(run.sample_age_s) > 0.5 * run.steps and 0.015 < np.median(run.sample_age_s) < 0.1
    assert run.stream_events.get('extrapolated', 0) > 0.5 * run.steps  # newest sample always 20-30 ms old
    diagnostics = [diagnostics_from_cdr(r.data) for r in read_bag(run.bag_path).records[m.DIAGNOSTICS]]
    warned = sum(d.level == WARN for d in diagnostics)  # each step not interpolated is a WARN
    assert warned == sum(d.values['stream_event'] != 'interpolated' for d in diagnostics) > 0.5 * run.steps
    assert int(diagnostics[-1].values['stream.extrapolated']) == run.stream_events['extrapolated']
    error = run.tracking.error_m[run.tracking.t_s > 0.1]
    assert error.mean() < 1e-3 and error.max() < 3e-3  # measured: mean 0.23-0.27 mm, max 0.5-1.0 mm
