"""``jaw-lab stream --delay-s/--blend-s`` and the controller's ``stream.delay_s``: defaults and refusals."""
from __future__ import annotations

import re
from pathlib import Path

import pytest

from jaw_sim.errors import ConfigError
from jaw_tasks.app.cli import main
from jaw_tasks.ros.node_settings import MEASURED_DELAY
from jaw_tasks.ros.stream_parameters import stream_delay_s
from tests.support.stream_cases import write_incisor_down_csv


def test_the_default_delay_is_measured_in_real_time_and_none_in_lock_step() -> None:
    assert stream_delay_s(MEASURED_DELAY, lock_step=False) is None  # TargetStream measures it
    assert stream_delay_s(MEASURED_DELAY, lock_step=True) == 0.0  # lock-step stays the library loop
    assert stream_delay_s(0.015, lock_step=True) == stream_delay_s(0.015, lock_step=False) == 0.015
    with pytest.raises(ConfigError, match=r'stream\.delay_s .*-1: one measured sample interval.*\[0\.0, 1\.0\]'):
        stream_delay_s(-0.5, lock_step=False)


@pytest.mark.parametrize(('option', 'value'), [('--delay-s', '-0.5'), ('--blend-s', '2'), ('--delay-s', 'nan')])
def test_a_bad_delay_or_blend_is_refused_before_anything_runs(tmp_path: Path, capfd: pytest.CaptureFixture[str],
                                                              option: str, value: str) -> None:
    csv = write_incisor_down_csv(tmp_path / 'down.csv')
    assert main(['stream', str(csv), '--out', str(tmp_path / 'run'), '--realtime', option, value]) == 2
    assert re.search(rf'{option} .*: a time in \[0, 1\] s', capfd.readouterr().err)
    assert not (tmp_path / 'run').exists()
