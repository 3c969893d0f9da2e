"""The controller node against the library loop on a stream: latency compensation, the rotation weight."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from jaw_sim.model import build_model
from jaw_tasks.io.formats import write_tracking
from jaw_tasks.ros.stream_graph import run_stream_graph


def _stream_67hz(path: Path, duration_s: float = 0.3) -> None:
    """The 67 Hz tracker stream of tests/support/mocap_streams.py (quantised) as a pose CSV."""
    from jaw_tasks.io.recording import TrackingRecording
    from tests.support.mocap_streams import tracker_samples

    samples = tracker_samples(duration_s)
    write_tracking(TrackingRecording(np.array([t for t, _, _ in samples]), R=np.array([R for _, R, _ in samples]),
                                     p_m=np.array([p for _, _, p in samples]), point='body_origin',
                                     source='mocap67'), path)


def _library_stream(path: Path, model):
    """The file's samples in a TargetStream interpolating the incisor, as the controller node reads them."""
    from jaw_tasks.core.target_stream import TargetStream
    from jaw_tasks.io.source import RecordedSource

    b = model.body_points_m[model.point_index('lower_incisor')]
    stream = TargetStream(point_m=b)
    for t_ns, R, p, _ in RecordedSource(path, model).due(10**12):
        stream.add(t_ns * 1e-9, R, p)
    return stream, b


@pytest.mark.ros
@pytest.mark.slow
def test_a_known_actuation_delay_is_compensated_by_the_controller_node_as_in_the_library(tmp_path: Path) -> None:
    """Lock-step, every answer applied two steps later (simulator ``actuation_delay_steps: 2``), chase
    time h, a 67 Hz stream quantised to 0.01 mm / 0.01 rad: the compensating controller answers each
    state for the step its activations are applied at, and the graph equals the library loop that
    does the same (``run_stream(..., delay_steps=2, compensate_latency=True)``) to 1e-9; without
    compensation the deadbeat loop spins up and the plausibility monitor stops it within 10 steps.
    Lock-step: no wall-clock assumption (passes on a slower machine)."""
    from jaw_tasks.analysis.series import series_from_bag
    from jaw_tasks.core.postures import posture
    from jaw_tasks.core.stream_run import StreamTask, run_stream

    model = build_model()
    _stream_67hz(tmp_path / 'mocap67.csv')
    run = run_stream_graph(tmp_path / 'mocap67.csv', tmp_path / 'compensated', actuation_delay_steps=2)
    assert run.errors == () and run.steps > 250 and run.compensated_steps == run.steps
    assert run.tracking.error_m.mean() < 0.01e-3  # measured 0.0008 mm (1 s stream), max 0.24 mm (from REST)

    plain = run_stream_graph(tmp_path / 'mocap67.csv', tmp_path / 'plain', actuation_delay_steps=2,
                             compensate_latency=False)
    assert any('implausible for a jaw' in e for e in plain.errors) and plain.steps < 10
    assert plain.compensated_steps == 0

    stream, b = _library_stream(tmp_path / 'mocap67.csv', model)
    library, report = run_stream(StreamTask('mocap67', posture('REST'), stream, run.steps * 1e-3, frame_point_m=b),
                                 delay_steps=2, compensate_latency=True)
    assert report.error is None and report.compensated_steps == run.steps == library.n
    graph = series_from_bag(run.bag_path, model)
    for column in ('p_m', 'twist', 'incisor_m'):
        np.testing.assert_allclose(graph[column], library[column], rtol=0, atol=1e-9, err_msg=column)


@pytest.mark.ros
@pytest.mark.slow
def test_a_rotation_weight_given_to_the_graph_is_the_library_s(tmp_path: Path) -> None:
    """``stream.rotation_weight_m`` (``jaw-lab stream --rotation-weight-m``): the graph equals
    ``run_stream`` with the same weight to 1e-9, and the weight changes the motion (a 67 Hz stream
    whose 0.01 rad steps the paper preset's 1e-3 m/rad all but ignores)."""
    from jaw_tasks.analysis.series import series_from_bag
    from jaw_tasks.core.postures import posture
    from jaw_tasks.core.stream_run import StreamTask, run_stream

    model = build_model()
    _stream_67hz(tmp_path / 'mocap67.csv', duration_s=0.15)
    weighted = run_stream_graph(tmp_path / 'mocap67.csv', tmp_path / 'weighted', rotation_weight_m=0.1)
    preset = run_stream_graph(tmp_path / 'mocap67.csv', tmp_path / 'preset')
    assert weighted.errors == preset.errors == () and weighted.steps == preset.steps > 100
    stream, b = _library_stream(tmp_path / 'mocap67.csv', model)
    library, report = run_stream(StreamTask('mocap67', posture('REST'), stream, weighted.steps * 1e-3,
                                            frame_point_m=b, rotation_weight_m=0.1))
    assert report.error is None and library.n == weighted.steps
    graph = series_from_bag(weighted.bag_path, model)
    for column in ('p_m', 'twist', 'incisor_m'):
        np.testing.assert_allclose(graph[column], library[column], rtol=0, atol=1e-9, err_msg=column)
    assert np.abs(series_from_bag(preset.bag_path, model)['twist'] - graph['twist']).max() > 1e-3


@pytest.mark.ros
def test_the_simulator_refuses_an_actuation_delay_in_real_time() -> None:
    """Real time has delays of its own; a known delay is a lock-step setting (named in the error)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    from jaw_sim.errors import ConfigError
    from jaw_tasks.ros.nodes.simulator import SimulatorNode

    context = Context()
    rclpy.init(context=context)
    try:
        with pytest.raises(ConfigError, match=r'^actuation_delay_steps: 2 needs lock_step: true'):
            SimulatorNode(context=context, parameter_overrides=[Parameter('lock_step', value=False),
                                                                Parameter('actuation_delay_steps', value=2)])
    finally:
        rclpy.try_shutdown(context=context)
