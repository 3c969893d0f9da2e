"""jaw_tasks.validation.runs_inverse: ArtiSynth's inverse run, tracking and the excitation pattern."""
from __future__ import annotations

import numpy as np
import pytest

from jaw_sim.backward_euler import BackwardEulerSimulator
from jaw_tasks.validation.compare import (
    agreement,
    distance_rms,
)
from jaw_tasks.validation.runs_forward import AS_RECORDED, RecordedDrive
from jaw_tasks.validation.runs_inverse import inverse, peak_pattern, replay
from tests.support.validation_cases import within


def test_inverse_tracking_and_excitation_pattern():
    run = inverse(duration_s=0.5)
    assert within(0.026, distance_rms(run.traces[0]), 0.01)  # vs ArtiSynth's incisor: measured 0.026 mm
    excitations = {a.column: a.correlation for a in agreement(run.traces[2])}
    assert min(excitations[m] for m in ('rip', 'ram', 'rpm', 'rgh')) > 0.98  # measured >= 0.997
    peak = peak_pattern(run, 0.5)
    assert peak['rip'][0] == pytest.approx(peak['rip'][1], rel=0.25)  # lateral pterygoid leads in both
    assert max(peak, key=lambda m: peak[m][0]) == 'rip' and max(peak, key=lambda m: peak[m][1]) == 'rip'


# ArtiSynth's inverse excitations replayed open-loop on our JawDemo model (no controller, no load).


def test_replayed_excitations_follow_artisynths_incisor_path():
    trace = replay()
    assert distance_rms(trace) <= 1.1 * 1.43 + 0.05  # measured 1.43 mm over the 19.3 mm opening and closing
    y, z = agreement(trace)[1:3]
    assert z.correlation > 0.99 and y.correlation > 0.9  # measured 0.9986 (z), 0.949 (y: ours slides back more)
    peak = int(np.argmin(np.abs(trace.t_s - 0.5)))
    assert abs(trace.ours[peak, 2] - trace.theirs[peak, 2]) < 1.0  # opening at peak: measured 19.98 vs 19.24 mm


def test_the_replay_follows_artisynth_when_stepped_as_artisynth_did():
    """JawDemo's inverse record was stepped with BackwardEuler too: the BackwardEuler-compatible step replays it."""
    trace = replay(stepper=BackwardEulerSimulator)
    assert distance_rms(trace) <= 1.1 * 0.079 + 0.01  # measured 0.079 mm (jaw_lab's own step: 1.43)
    peak = int(np.argmin(np.abs(trace.t_s - 0.5)))
    assert abs(trace.ours[peak, 2] - trace.theirs[peak, 2]) < 0.1


def test_the_jawlarynxdemo_lateral_pterygoid_scale_does_not_hold_in_jawdemo():
    """leftchew's weaker lateral pterygoids make the JawDemo replay worse (1.43 -> 1.76 mm): another session."""
    scaled = replay(drive=RecordedDrive(force_scale=AS_RECORDED.force_scale))
    assert distance_rms(scaled) > 1.1 * distance_rms(replay())
