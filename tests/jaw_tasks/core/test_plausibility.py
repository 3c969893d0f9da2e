"""jaw_tasks.core.plausibility: the monitor fires on a 180-degree flip and bounds a turn beyond the workspace."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from jaw_sim.model import build_model
from jaw_sim.rotations import exp_so3, log_so3
from jaw_tasks.core.loop import RunConfig
from jaw_tasks.core.plausibility import PlausibilityLimits
from jaw_tasks.core.postures import posture
from jaw_tasks.core.stream_run import StreamTask, run_stream
from tests.support.mocap_streams import incisor_b
from tests.support.stream_cases import _stream


def _turning_stream(angle_rad, duration_s, start_s=0.0, about_condyle=False):
    """Rotation about the right condyle's hinge axis to ``angle_rad`` over ``duration_s`` from ``start_s``."""
    rest = posture('REST')
    hinge = log_so3(posture('OPEN').R @ posture('IP').R.T)
    model = build_model()
    condyle_b = model.body_points_m[model.point_index('right_condyle')]
    pivot = rest.R @ condyle_b + rest.p_m
    samples = []
    for t in np.arange(0.0, start_s + duration_s + 0.05, 0.01):
        R = exp_so3(hinge / np.linalg.norm(hinge) * angle_rad * min(max(t - start_s, 0.0) / duration_s, 1.0)) @ rest.R
        samples.append((t, R, pivot - R @ condyle_b))
    return _stream(samples, point_m=condyle_b if about_condyle else None)


@pytest.mark.parametrize('action', ['stop', 'hold'])
def test_monitor_fires_on_a_target_flipping_to_180_degrees(action):
    """From 0.1 s the tracker reports the jaw turned by 180 deg (as a flipped marker assignment would);
    the stream interpolates about the condyle, so the condyle stays on the joint and the rotation is what fires."""
    task = StreamTask('flip', posture('REST'), _turning_stream(np.pi, 0.01, start_s=0.1, about_condyle=True), 0.3,
                      frame_point_m=incisor_b())
    series, report = run_stream(task, RunConfig(), limits=PlausibilityLimits(action=action))
    if action == 'stop':  # the first step of the flip asks for 314 rad/s
        assert report.error.startswith('t = 0.100 s: target exceeds max_incisor_speed_m_s = 1 ')
        assert series.n == 100
    else:
        assert report.error is None and series.n == 300
        assert report.held_target_steps == sum(report.monitor_counts.values()) == 200
        assert report.monitor_counts['max_rotation_rad'] > 150
        assert max(np.linalg.norm(log_so3(Rotation.from_quat(q).as_matrix())) for q in series['quaternion']) < 0.5


def test_a_turn_beyond_the_workspace_is_tracked_least_squares_until_the_error_bound():
    """Turning on at 1 rad/s, the fragment falls behind (no crash, QPs optimal) until the incisor is
    10 mm off its target: the monitor's tracking-error bound ends the run."""
    task = StreamTask('turn', posture('REST'), _turning_stream(np.pi, 3.0), 0.6, frame_point_m=incisor_b())
    series, report = run_stream(task, RunConfig())
    assert 'state exceeds max_tracking_error_m = 0.01' in report.error
    assert set(series.qp_status) == {'optimal'} and 0.1 < series['t_s'][-1] < 0.5
    assert series['position_error_m'][-1] > 5e-3
