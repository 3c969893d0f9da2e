"""The live-driver case: a stand-in tracker driver process drives the real-time graph (test and bench).

The driver (``tests/support/mocap_driver.py``) publishes a splint rigid body in a tracker frame at
100 Hz with +-2 ms jitter, 5 % dropped frames and 20 ms latency; ``mocap_source`` relays it with
the registration from the static pose the driver reports at IP. The graph runs 1.5 s of sim time
at h = 10 ms, extrapolating up to 0.1 s past the newest sample, chase time 30 ms.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from jaw_inverse.settings import ControllerConfig
from jaw_sim.rotations import quaternion_xyzw
from jaw_tasks.core.loop import RunConfig
from jaw_tasks.core.postures import posture
from jaw_tasks.core.tracking import RigidTransform, body_in_rigid_body, compose
from jaw_tasks.ros.graph import node_environment
from jaw_tasks.ros.stream_graph import StreamGraphRun, run_live_graph
from tests.support.paths import REPO_ROOT

TRACKER_TO_SKULL = RigidTransform(Rotation.from_rotvec([0.2, -1.0, 0.4]).as_matrix(), np.array([0.3, -0.1, 0.9]))


SPLINT_IN_BODY = RigidTransform(Rotation.from_rotvec([0.0, 0.3, 0.1]).as_matrix(), np.array([0.0, -0.09, 0.02]))


#: Simulated time of a run, s, and its step, s.
DURATION_S, H_S = 1.5, 0.01


def seven(t: RigidTransform) -> list[float]:
    """``[x_m, y_m, z_m, qx, qy, qz, qw]`` of ``t``."""
    return [*t.p_m.tolist(), *quaternion_xyzw(t.R).tolist()]


def run_live_driver_case(out_dir: Path, processes: bool, activation_timeout_s: float = 10.0) -> StreamGraphRun:
    """Start the driver process, run the live graph (one process, or one per node), stop the driver.

    ``activation_timeout_s``: the simulator's wait for the first answer (a test gives the nodes'
    start-up on a busy machine as long as the run's timeout).
    """
    ip = posture('IP')
    skull_to_tracker = RigidTransform(TRACKER_TO_SKULL.R.T, -TRACKER_TO_SKULL.R.T @ TRACKER_TO_SKULL.p_m)
    static = compose(skull_to_tracker, compose(RigidTransform(ip.R, ip.p_m), SPLINT_IN_BODY))  # the static trial
    registration = body_in_rigid_body(static, ip.R, ip.p_m, TRACKER_TO_SKULL)
    driver = subprocess.Popen(
        [sys.executable, '-P', str(REPO_ROOT / 'tests' / 'support' / 'mocap_driver.py'), '--topic', '/tracker/jaw/pose',
         '--seconds', '60', '--tracker-to-skull', *map(str, seven(TRACKER_TO_SKULL)),
         '--splint-in-body', *map(str, seven(SPLINT_IN_BODY))], env=node_environment(), stdout=subprocess.DEVNULL)
    try:
        config = RunConfig(h_s=H_S, controller=ControllerConfig(chase_time_s=0.03))  # chase ~ 3 sample intervals
        return run_live_graph('/tracker/jaw/pose', out_dir, DURATION_S, config,
                              tracker_to_skull=tuple(seven(TRACKER_TO_SKULL)),
                              body_in_rigid_body=tuple(seven(registration)), horizon_s=0.1, processes=processes,
                              activation_timeout_s=activation_timeout_s)
    finally:
        driver.terminate()
        try:
            driver.wait(timeout=120)  # a guard: on a busy machine its shutdown took more than 10 s
        except subprocess.TimeoutExpired:
            driver.kill()
            driver.wait()
