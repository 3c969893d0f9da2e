"""A live tracker driver (a separate process) drives the real-time graph through ``mocap_source``."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from jaw_tasks.bag.reader import read_bag
from jaw_tasks.wire import messages as m
from jaw_tasks.wire.diagnostics import WARN, diagnostics_from_cdr
from tests.support.live_cases import run_live_driver_case


@pytest.mark.ros
@pytest.mark.slow
@pytest.mark.parametrize('processes', [False, True], ids=['one_process', 'processes'])
def test_live_driver_with_jitter_drops_and_latency_is_tracked_in_real_time(tmp_path: Path, processes: bool) -> None:
    """The case of :mod:`tests.support.live_cases` (100 Hz, +-2 ms jitter, 5 % dropped, 20 ms latency,
    tracker frame; h = 10 ms, 1.5 s), in one process and with one process per node.

    The bag must hold every sample the controller used (else the graph reports an error: the
    tracking errors would be measured against the wrong target). With one process per node the
    recorder once matched the stream 0.5 s late, a 4.5 mm "error", before ``mocap_source`` waited for it.
    Bounds hold on a 3x slower machine: at ~1 ms of compute per 10 ms step the graph has 10x headroom
    (measured beside two busy-looping processes on 2 cores: 0-35 late steps, 0.24-0.29 mm mean;
    ``python bench/bench_live_driver.py``).
    """
    run = run_live_driver_case(tmp_path / 'live', processes)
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
    assert error.mean() < 1e-3 and error.max() < 3e-3  # measured: mean 0.22-0.29 mm, max 0.42-0.56 mm
