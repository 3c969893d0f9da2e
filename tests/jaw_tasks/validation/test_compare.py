"""jaw_tasks.validation.compare: RMS, maximum, correlation and lag on known signals."""
from __future__ import annotations

import numpy as np
import pytest

from jaw_tasks.validation.compare import (
    Trace,
    agreement,
    best_lag_s,
    correlation,
    distance_rms,
)


def test_metrics_on_known_signals():
    t = np.linspace(0.0, 2.0, 201)
    a = np.sin(2 * np.pi * t)
    assert correlation(a, 2 * a + 1) == pytest.approx(1.0)
    assert best_lag_s(t, np.sin(2 * np.pi * (t - 0.05)), a) == pytest.approx(0.05, abs=1e-9)
    trace = Trace('x', 'mm', t, np.column_stack([a + 0.3, a, a]), np.column_stack([a, a, a]), ('x', 'y', 'z'), True)
    assert distance_rms(trace) == pytest.approx(0.3) and agreement(trace)[0].max_abs == pytest.approx(0.3)
