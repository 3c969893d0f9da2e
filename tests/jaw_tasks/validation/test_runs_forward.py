"""jaw_tasks.validation.runs_forward: ArtiSynth's recorded forward runs (hingeopenchew, leftchew) reproduced."""
from __future__ import annotations

import numpy as np
import pytest

from jaw_tasks.io.artisynth_probes import read_probe_data
from jaw_tasks.validation.compare import (
    agreement,
    distance_rms,
    mean_correlation,
)
from jaw_tasks.validation.runs_forward import hingeopenchew, leftchew
from jaw_tasks.validation.setups import reference_dir
from tests.support.validation_cases import within


def test_hingeopenchew_opening():
    run = hingeopenchew(duration_s=0.4)
    assert within(3.15, distance_rms(run.traces[0]), 0.1)  # measured 3.15 mm over 0-0.4 s (hyoid fixed)
    assert mean_correlation(run.traces[-1], 1.0) > 0.93  # muscle forces: measured 0.948


def test_leftchew_opening():
    """Run with ArtiSynth's left/right muscle names mirrored (docs/validation.md); as named x has the other sign."""
    run = leftchew(duration_s=0.4)
    assert within(6.41, distance_rms(run.traces[0]), 0.1)  # measured 6.41 mm over 0-0.4 s (z 6.34: opening)
    x = agreement(run.traces[0])[0]
    assert x.correlation > 0.95 and within(0.81, x.rms, 0.05)  # measured 0.991, 0.81 mm (as named -0.991, 3.85)
    assert mean_correlation(run.traces[-1], 1.0) > 0.97  # muscle forces (by input): measured 0.987


def test_leftchew_recorded_passive_forces_fit_the_mirrored_muscles():
    """Independent of our dynamics: ArtiSynth's own pose and forces say its r-named muscles were on the +x side."""
    from jaw_tasks.validation.muscle_sides import side_test
    test = side_test('leftchew', 'leftchew.art')
    assert test.rms_mirrored_N == pytest.approx(0.123, abs=0.01)  # measured 0.123 N
    assert test.rms_as_named_N == pytest.approx(0.277, abs=0.01)  # measured 0.277 N
    assert test.rms_mirrored_N < 0.5 * test.rms_as_named_N


def test_leftchew_bolus_acts_at_the_x_negative_molar():
    """ArtiSynth's recorded rightbolus force follows its FoodBolus law at rbite (x < 0) on its recorded pose."""
    from jaw_sim.model import model_data
    from jaw_tasks.validation.muscle_sides import recorded_pose
    t_s, rotation, position_m = recorded_pose('leftchew')
    plane = model_data()['constraints']['RBITE']
    normal, point = np.asarray(plane['normal']), np.asarray(plane['point_m'])
    force = read_probe_data(reference_dir() / 'leftchew/rightBolusForce.raw').at(t_s)[:, 0]
    on = force > 0
    rms = {}
    for side in (-1.0, 1.0):
        molar = np.array([side * abs(point[0]), point[1], point[2]])
        gap_mm = 1e3 * ((np.einsum('kij,j->ki', rotation, molar) + position_m - molar) @ normal)
        law = np.where((gap_mm < 10.0) & (gap_mm > 0.001), 3.5 * (10.0 - gap_mm), 0.0)  # JawDemo: 35 N / 10 mm
        rms[side] = np.sqrt(np.mean((law - force)[on] ** 2))
    assert rms[-1.0] < 1.0 and rms[1.0] > 2.0  # measured 0.96 N at x < 0, 2.41 N at x > 0


# The forward JawLarynxDemo runs driven as ArtiSynth's record says (tone, lateral pterygoid forces), short windows.
#
# Bounds: the figure measured when this test was written plus 10 % and 0.05 mm; the same runs driven as
# the probes alone say (``AS_PROBED``, the previous set-up) measured 3.15 and 6.41 mm, and fail them.


def test_hingeopenchew_opening_with_the_recorded_closer_tone():
    run = hingeopenchew(duration_s=0.4)
    assert distance_rms(run.traces[0]) <= 1.1 * 2.08 + 0.05  # measured 2.08 mm (as probed 3.15)
    assert mean_correlation(run.traces[-1], 1.0) > 0.93  # muscle forces: measured 0.944
    assert any('closer tone 0.001' in note for note in run.notes)


def test_leftchew_opening_with_the_recorded_drive():
    run = leftchew(duration_s=0.4)
    assert distance_rms(run.traces[0]) <= 1.1 * 3.38 + 0.05  # measured 3.38 mm (as probed 6.41; z 3.15 vs 6.34)
    x = agreement(run.traces[0])[0]
    assert x.correlation > 0.95  # measured 0.990: the mirrored sides still hold
    assert mean_correlation(run.traces[-1], 1.0) > 0.97  # muscle forces: measured 0.987


def test_hingeopenchew_rests_on_the_midline_as_artisynth():
    """JawLarynxDemo's lateral walls sit at offset 0 (its build is JawDemo.build): at rest after the closure
    (0.6-0.75 s) ArtiSynth's incisor is at x = 0.01 mm, ours at 0.00; with JawModel's 0.1 mm clearance at 0.10."""
    trace = hingeopenchew(duration_s=0.76).traces[0]
    rest = (trace.t_s > 0.6) & (trace.t_s < 0.75)
    assert np.sqrt(np.mean((trace.ours[rest, 0] - trace.theirs[rest, 0]) ** 2)) < 0.03  # measured 0.010 (was 0.090)
