"""jaw_tasks.validation.drive_rerun: hingeopenchew's old record, today's ArtiSynth rerun and jaw_lab's run."""
from __future__ import annotations

import numpy as np
import pytest

from jaw_tasks.validation.compare import agreement, distance_rms, mean_correlation
from jaw_tasks.validation.drive_rerun import ours_vs_rerun, rerun_vs_record
from jaw_tasks.validation.runs_forward import AS_PROBED, hingeopenchew
from tests.support.validation_cases import within


def test_the_record_is_not_reproduced_by_artisynth_itself():
    """Today's rerun is 2.16 mm from the old record (rms.txt: x/y/z 0.312 / 1.103 / 1.836 mm), TMJs < 0.4 mm."""
    rms = rerun_vs_record()
    assert rms['lowerincisor'] == pytest.approx(np.sqrt(0.312 ** 2 + 1.103 ** 2 + 1.836 ** 2), abs=0.01)
    assert rms['rtmj_condyle'] < 0.4 and rms['ltmj_condyle'] < 0.4


def test_jaw_lab_as_probed_against_the_rerun_with_forces():
    run = hingeopenchew(drive=AS_PROBED, duration_s=0.4)
    incisor, muscles, joints = ours_vs_rerun(run)
    assert within(1.969, distance_rms(incisor), 0.05)  # measured 0-0.4 s (1.67 mm over the whole run)
    assert mean_correlation(muscles, 1.0) > 0.98  # measured 0.989
    assert max(a.rms for a in agreement(muscles)) < 0.15  # N; measured 0.135
    by_name = {a.column: a for a in agreement(joints)}
    assert by_name['LTMJ'].correlation > 0.98 and by_name['RTMJ'].correlation > 0.95  # measured 0.992, 0.963
    assert by_name['RTMJ'].rms < 0.33 and by_name['RBITE'].reference_range == 0.0  # no bolus before 0.4 s


def test_a_result_without_its_run_is_refused():
    run = hingeopenchew(drive=AS_PROBED, duration_s=0.01)
    bare = type(run)(run.name, run.setup, run.traces)
    with pytest.raises(ValueError, match='carries no forward run'):
        ours_vs_rerun(bare)
