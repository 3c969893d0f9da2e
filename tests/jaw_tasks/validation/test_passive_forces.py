"""jaw_tasks.validation.passive_forces: JawDemo's passive runs with forces, both steppings, vs ArtiSynth's reruns.

Short windows at the agreement measured (bounds 10 % + a small slack); the full runs are in
``jaw-lab validate`` (incisorForce 0.001 / 0.018 mm, stiffness 0.008 / 0.009 mm over 10 / 20 s).
"""
from __future__ import annotations

import numpy as np
import pytest

from jaw_tasks.validation.compare import distance_rms
from jaw_tasks.validation.passive_forces import (
    lateral_wall_squeeze,
    passive_forces,
    rotation_about_x_deg,
    wall_pair_net_per_newton,
)
from tests.support.validation_cases import within


def _traces(comparison):
    return {t.name.split(': ', 1)[1]: t for t in comparison.result.traces}


def _max_diff(trace) -> np.ndarray:
    return np.abs(trace.ours - trace.theirs).max(axis=0)


def test_incisor_force_each_stepping_matches_its_integrator_and_only_backward_euler_the_record():
    own, be = passive_forces('incisorForce', 'jaw_lab', 1.0), passive_forces('incisorForce', 'BackwardEuler', 1.0)
    for comparison, incisor_mm in ((own, 0.0003), (be, 0.0006)):
        tr = _traces(comparison)
        assert within(incisor_mm, distance_rms(tr['incisor displacement']), 0.001)
        assert distance_rms(tr['rtmj displacement']) < 0.001 and distance_rms(tr['ltmj displacement']) < 0.001
        assert _max_diff(tr['jaw rotation about x']).max() < 0.002  # deg; measured 0.0006 / 0.0009
        assert _max_diff(tr['muscle force']).max() < 0.001  # N; measured 1e-4
        tmj = [tr['constraint force'].columns.index(c) for c in ('RTMJ', 'LTMJ')]
        assert _max_diff(tr['constraint force'])[tmj].max() < 0.17  # N; measured 0.147 / 0.141 (the release)
        ours, theirs = comparison.engagement['RTMJ'][:2]
        assert ours == theirs > 0.97  # engaged from the first loaded sample on
    assert within(0.0316, be.old_record_mm, 0.005)  # the old record is BackwardEuler's ...
    assert own.old_record_mm > 30 * be.old_record_mm  # ... not the constrained step's (measured 1.327 mm)


def test_stiffness_lateral_walls_squeeze_only_in_artisynth_and_cancel():
    be = passive_forces('stiffness', 'BackwardEuler', 2.2)
    tr = _traces(be)
    assert within(0.0117, distance_rms(tr['incisor displacement']), 0.002)  # through the squeeze at 2.05-2.11 s
    walls = [tr['constraint force'].columns.index(c) for c in ('RLTRL', 'LLTRL')]
    assert tr['constraint force'].theirs[:, walls].max() == pytest.approx(10.92, abs=0.01)
    assert tr['constraint force'].ours[:, walls].max() < 0.05  # measured 0.031 N
    squeeze = lateral_wall_squeeze()
    assert squeeze.samples_s[0] == pytest.approx(2.05) and len(squeeze.samples_s) == 63
    per_newton = wall_pair_net_per_newton()
    assert per_newton == pytest.approx(0.0348, abs=0.0005)  # mirrored rows: net wrench per N of squeeze
    assert squeeze.max_net_N == pytest.approx(per_newton * squeeze.max_wall_N, rel=0.02)  # 0.381 vs 0.380 N
    assert squeeze.max_net_x_N < 0.001  # the x components cancel
    assert lateral_wall_squeeze(folder='ConstrainedBackwardEuler/').max_wall_N == 0.0


def test_stiffness_jaw_labs_step_matches_constrained_backward_euler():
    own = passive_forces('stiffness', 'jaw_lab', 2.2)
    tr = _traces(own)
    assert within(0.0148, distance_rms(tr['incisor displacement']), 0.002)
    bites = [tr['constraint force'].columns.index(c) for c in ('RBITE', 'LBITE')]
    assert _max_diff(tr['constraint force'])[bites].max() < 0.27  # N; measured 0.241 (peaks of 5.2 N)
    assert own.engagement['RBITE'][0] == pytest.approx(own.engagement['RBITE'][1], abs=0.01)


def test_rotation_about_x_of_a_known_rotation():
    angle = np.radians(20.0)
    R = np.array([[1, 0, 0], [0, np.cos(angle), -np.sin(angle)], [0, np.sin(angle), np.cos(angle)]])
    assert rotation_about_x_deg(R[None]) == pytest.approx([20.0])
