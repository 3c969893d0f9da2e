"""The forward JawLarynxDemo runs driven as ArtiSynth's record says (tone, lateral pterygoid forces), short windows.

Bounds: the figure measured when this test was written plus 10 % and 0.05 mm; the same runs driven as
the probes alone say (``AS_PROBED``, the previous set-up) measured 3.15 and 6.41 mm, and fail them.
"""
from __future__ import annotations

import numpy as np

from jaw_tasks.validation.compare import agreement, distance_rms, mean_correlation
from jaw_tasks.validation.runs_forward import hingeopenchew, leftchew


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
