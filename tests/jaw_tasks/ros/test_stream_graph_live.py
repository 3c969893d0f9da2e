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
def test_live_driver_with_jitter_drops_and_latency_is_relayed_counted_and_recorded(tmp_path: Path,
                                                                                    processes: bool) -> None:
    """The case of :mod:`tests.support.live_cases` (100 Hz, +-2 ms jitter, 5 % dropped, 20 ms latency,
    tracker frame; h = 10 ms, 1.5 s), in one process and with one process per node.

    What holds on any machine, however busy: every step runs and each late one is marked; the bag
    holds every sample the controller used (else the graph reports an error: the tracking errors
    would be measured against the wrong target; with one process per node the recorder once matched
    the stream 0.5 s late before ``mocap_source`` waited for it); no sample arrives before the
    driver's latency; each step's stream event is counted and marked; the only error allowed is the
    plausibility monitor's stop of a jaw that lags too far behind. How well it tracks in real time
    (late steps, incisor error: 0.24-0.29 mm mean beside two busy loops) is measured by
    ``python bench/bench_live_driver.py``, not asserted here.
    """
    run = run_live_driver_case(tmp_path / 'live', processes, activation_timeout_s=120.0)
    assert run.steps == 150, run.errors
    # the only error a busy machine may cause: late steps let the jaw lag until the monitor stops it, as it should
    # (measured beside two busy loops: 118 and 149 of 150 steps late, one run stopped at 10.2 mm), and with
    # it the other node processes end
    monitor_stops = [error for error in run.errors if 'implausible for a jaw' in error]
    assert len(monitor_stops) <= 1 and all(e in monitor_stops or 'exit status' in e for e in run.errors), run.errors
    contents = read_bag(run.bag_path)
    assert len(contents.records.get(m.SIM_LATE_STEPS, ())) == run.late_steps  # each late step marked
    assert 0 < run.sent <= run.samples
    ages = np.array(run.relayed_ages_s)
    assert len(ages) == run.samples and ages.min() > 0.015  # the driver's 20 ms latency (less its 2 ms jitter)
    assert 0 < len(run.sample_age_s) <= run.steps  # per answer (the last states may go unanswered at the end)
    diagnostics = [diagnostics_from_cdr(r.data) for r in contents.records[m.DIAGNOSTICS]]
    answered = [d for d in diagnostics if 'stream_event' in d.values]  # not the step the monitor stopped
    assert len(answered) >= len(diagnostics) - 1
    warned = sum(d.level == WARN for d in answered)  # each step not interpolated is a WARN
    assert warned == sum(d.values['stream_event'] != 'interpolated' for d in answered)
    totals = [int(d.values['stream.extrapolated']) for d in diagnostics if 'stream.extrapolated' in d.values]
    counted = run.stream_events.get('extrapolated', 0)
    assert totals == sorted(totals) and (totals[-1] == counted if not run.errors else totals[-1] <= counted)
    assert np.isfinite(run.tracking.error_m).all()
