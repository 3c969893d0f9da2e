"""jaw_tasks.validation.runs_passive: ArtiSynth's passive runs (incisorForce, stiffness, stability)."""
from __future__ import annotations

import numpy as np
import pytest

from jaw_tasks.io.artisynth_probes import read_probe_data
from jaw_tasks.validation.compare import (
    agreement,
    distance_rms,
)
from jaw_tasks.validation.runs_passive import incisor_force, stability, stiffness
from jaw_tasks.validation.setups import reference_dir
from tests.support.validation_cases import within


def test_incisor_force_release_and_ramp():
    run = incisor_force(duration_s=1.0)
    trace = run.traces[0]
    early = trace.t_s <= 0.1  # gravity release, load < 0.12 N: measured 0.15 mm
    assert np.sqrt(np.mean(np.sum((trace.ours[early] - trace.theirs[early]) ** 2, axis=1))) < 0.2
    assert within(1.29, distance_rms(trace), 0.05)  # measured 1.29 mm over 0-1 s
    assert min(a.correlation for a in agreement(trace)[1:3]) > 0.998  # measured 0.9994 (y), 0.9996 (z)


def test_stiffness_first_push():
    trace = stiffness(duration_s=1.0).traces[0]
    assert within(0.81, distance_rms(trace), 0.05)  # measured 0.81 mm over 0-1 s
    assert agreement(trace)[2].correlation > 0.90  # z: measured 0.922


def test_stability_reference_is_another_model():
    """ArtiSynth's stability run moves 2.37 mm in 10 ms, its JawDemo incisorForce run (and ours) 0.58 mm."""
    ours = stability(duration_s=0.05).traces[0]
    stab = read_probe_data(reference_dir() / 'stability/pos.txt')
    demo = read_probe_data(reference_dir() / 'incisorForce/incDisp.raw')
    at = int(np.argmin(np.abs(ours.t_s - 0.01)))
    assert np.linalg.norm(stab.at(0.01) - stab.values[0]) == pytest.approx(2.37, abs=0.01)
    assert np.linalg.norm(demo.at(0.01)) == pytest.approx(0.58, abs=0.01)
    assert np.linalg.norm(ours.ours[at]) == pytest.approx(np.linalg.norm(demo.at(0.01)), abs=0.02)
