"""jaw_tasks.validation.statics: the static residual balances our own run but not ArtiSynth's pose."""
from __future__ import annotations

import numpy as np
import pytest

from jaw_tasks.validation.runs_passive import incisor_force


def test_static_residual_balances_our_own_run_but_not_artisynths_configuration():
    """The incisorForce gap is in the static forces: our run is in quasi-static balance, ArtiSynth's pose is not."""
    from jaw_tasks.validation.statics import residual_at, static_residual
    ours = incisor_force(duration_s=3.0).traces[0]
    theirs = static_residual(3.0)
    mine = residual_at(ours.ours[int(np.argmin(np.abs(ours.t_s - 3.0)))], theirs.load_N, 3.0)
    assert abs(mine.total[1]) < 0.08 and abs(mine.total[0]) < 0.01  # measured 0.043 N, 0.0058 N m (lag)
    assert theirs.total[1] == pytest.approx(-0.621, abs=0.02)  # measured: 0.62 N left pushing backward
    assert theirs.total[0] == pytest.approx(0.029, abs=0.002)  # and 0.029 N m opening
