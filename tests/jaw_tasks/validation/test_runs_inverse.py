"""jaw_tasks.validation.runs_inverse: ArtiSynth's inverse run, tracking and the excitation pattern."""
from __future__ import annotations

import pytest

from jaw_tasks.validation.compare import (
    agreement,
    distance_rms,
)
from jaw_tasks.validation.runs_inverse import inverse, peak_pattern
from tests.support.validation_cases import within


def test_inverse_tracking_and_excitation_pattern():
    run = inverse(duration_s=0.5)
    assert within(0.026, distance_rms(run.traces[0]), 0.01)  # vs ArtiSynth's incisor: measured 0.026 mm
    excitations = {a.column: a.correlation for a in agreement(run.traces[2])}
    assert min(excitations[m] for m in ('rip', 'ram', 'rpm', 'rgh')) > 0.98  # measured >= 0.997
    peak = peak_pattern(run, 0.5)
    assert peak['rip'][0] == pytest.approx(peak['rip'][1], rel=0.25)  # lateral pterygoid leads in both
    assert max(peak, key=lambda m: peak[m][0]) == 'rip' and max(peak, key=lambda m: peak[m][1]) == 'rip'
