"""``run_stream_graph`` in one process per node (as ``ros2 run`` starts them) against one process."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from jaw_sim.model import build_model
from jaw_tasks.bag.reader import read_bag
from jaw_tasks.core.loop import run_task
from jaw_tasks.core.tasks import make_task
from jaw_tasks.io.export import recording_from_series
from jaw_tasks.io.formats import write_tracking
from jaw_tasks.ros.stream_graph import run_stream_graph
from jaw_tasks.wire import messages as m


@pytest.mark.ros
@pytest.mark.slow
def test_a_lock_step_file_streamed_in_processes_gives_the_bag_of_one_process(tmp_path: Path) -> None:
    """REST->OPEN exported at 100 Hz with 0.2 mm marker noise and 5 % dropped frames (C3D): the node
    processes' bag holds the same bytes on /jaw/state and /jaw/activations as the one-process bag, and
    the summaries agree (steps, samples, dropouts, stream events)."""
    recording = recording_from_series(run_task(make_task('rest_to_open')), build_model(), 100.0, noise_m=0.2e-3,
                                      drop_fraction=0.05, seed=3)
    write_tracking(recording, tmp_path / 'noisy.c3d')
    one = run_stream_graph(tmp_path / 'noisy.c3d', tmp_path / 'one')
    many = run_stream_graph(tmp_path / 'noisy.c3d', tmp_path / 'many', processes=True)
    for run in (one, many):
        assert run.errors == () and run.steps == 489 and run.late_steps == 0
        assert run.stream_events == {'interpolated': 489} and len(run.sample_age_s) == 489
        assert run.samples == recording.n and run.dropouts == 2 and run.sent == recording.n - 2
        assert max(run.sample_age_s) <= -1e-3 + 1e-12  # lock-step: a sample after the step is held
    # which samples have arrived when a state is answered depends on timing (not the targets, interpolated)
    assert (tmp_path / 'many' / 'graph_params.yaml').exists()
    for topic in (m.STATE, m.ACTIVATIONS, m.MUSCLES):
        ones, manys = ([r.data for r in read_bag(run.bag_path).records[topic]] for run in (one, many))
        assert len(ones) == len(manys) >= 489 and ones == manys  # bit-identical
    assert (many.tracking.error_m == one.tracking.error_m).all()


def _stream_67hz(path: Path, duration_s: float = 0.3) -> None:
    """The 67 Hz tracker stream of tests/mocap_streams.py (quantised) as a pose CSV."""
    from jaw_tasks.io.recording import TrackingRecording
    from tests.mocap_streams import tracker_samples

    samples = tracker_samples(duration_s)
    write_tracking(TrackingRecording(np.array([t for t, _, _ in samples]), R=np.array([R for _, R, _ in samples]),
                                     p_m=np.array([p for _, _, p in samples]), point='body_origin',
                                     source='mocap67'), path)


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
    from jaw_tasks.core.target_stream import TargetStream
    from jaw_tasks.io.source import RecordedSource

    model = build_model()
    _stream_67hz(tmp_path / 'mocap67.csv')
    run = run_stream_graph(tmp_path / 'mocap67.csv', tmp_path / 'compensated', actuation_delay_steps=2)
    assert run.errors == () and run.steps > 250 and run.compensated_steps == run.steps
    assert run.tracking.error_m.mean() < 0.01e-3  # measured 0.0008 mm (1 s stream), max 0.24 mm (from REST)

    plain = run_stream_graph(tmp_path / 'mocap67.csv', tmp_path / 'plain', actuation_delay_steps=2,
                             compensate_latency=False)
    assert any('implausible for a jaw' in e for e in plain.errors) and plain.steps < 10
    assert plain.compensated_steps == 0

    stream, b = TargetStream(), model.body_points_m[model.point_index('lower_incisor')]
    stream.point_m = b
    for t_ns, R, p, _ in RecordedSource(tmp_path / 'mocap67.csv', model).due(10**12):
        stream.add(t_ns * 1e-9, R, p)
    library, report = run_stream(StreamTask('mocap67', posture('REST'), stream, run.steps * 1e-3, frame_point_m=b),
                                 delay_steps=2, compensate_latency=True)
    assert report.error is None and report.compensated_steps == run.steps == library.n
    graph = series_from_bag(run.bag_path, model)
    for column in ('p_m', 'twist', 'incisor_m'):
        np.testing.assert_allclose(graph[column], library[column], rtol=0, atol=1e-9, err_msg=column)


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
