"""``run_stream_graph`` in one process per node (as ``ros2 run`` starts them) against one process."""
from __future__ import annotations

from pathlib import Path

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
