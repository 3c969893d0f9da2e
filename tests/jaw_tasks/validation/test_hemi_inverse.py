"""jaw_tasks.validation.hemi_inverse: jaw_lab's controller on the hemi tasks vs ArtiSynth's TrackingController.

Short windows of the five tasks at the agreement measured (bounds: 10 % + a small slack); the
full comparison is ``jaw-lab validate``.
"""
from __future__ import annotations

import numpy as np
import pytest

from jaw_sim.model import ModelConfig, build_model
from jaw_tasks.core.tasks import make_task
from jaw_tasks.validation.hemi_inverse import (
    ANCHOR,
    H_S,
    LeadingTrajectory,
    capacities,
    compare_task,
    hemi_run,
    replay_excitations,
    variant_behaviour,
    variant_vs_anchor_pp,
)
from jaw_tasks.validation.reference_artisynth import hemi_timeseries
from tests.support.validation_cases import within


def _overall_rms_pp(comparison) -> float:
    return float(np.sqrt(np.mean(comparison.rms_pp ** 2)))


def test_rows_are_step_ends_and_the_lead_is_one_step():
    """ArtiSynth's row k holds the targets at the end of step k: its trajectory pose (to 2e-5 mm) and bite force."""
    model = build_model(ModelConfig())
    incisor_b = model.body_points_m[model.point_index('lower_incisor')]
    for name in ('rest_to_open', 'open_to_close'):
        task, ref = make_task(name), hemi_timeseries(ANCHOR, name)
        theirs = ref.stack(['inctgt_x_mm', 'inctgt_y_mm', 'inctgt_z_mm'])
        lead = LeadingTrajectory(task.trajectory.start, task.trajectory.end, task.trajectory.duration_s, H_S)
        for k in (0, 100, 250, 400):
            R, p = task.trajectory.pose_at((k + 1) * H_S)
            assert np.abs(1e3 * (R @ incisor_b + p) - theirs[k]).max() < 2e-5
            R0, p0 = task.trajectory.pose_at(k * H_S)
            assert k == 0 or np.abs(1e3 * (R0 @ incisor_b + p0) - theirs[k]).max() > 1e-3
            assert all(np.allclose(x, y) for x, y in zip(lead.pose_at(k * H_S), task.trajectory.pose_at((k + 1) * H_S)))
    clench, ref = make_task('clench_dev15'), hemi_timeseries(ANCHOR, 'clench_dev15')
    for k in (0, 50, 100, 300):
        assert clench.bite_target_N((k + 1) * H_S) == pytest.approx(ref['bite_target_N'][k], abs=1e-8)


def test_rest_to_open_window_agrees_with_the_lead_and_not_without():
    lead = compare_task('rest_to_open', hemi_run('rest_to_open', 0.3))
    none = compare_task('rest_to_open', hemi_run('rest_to_open', 0.3, lead_s=0.0))
    assert within(0.0332, _overall_rms_pp(lead), 0.005)  # measured 0.033 pp over 0-0.3 s
    assert _overall_rms_pp(none) > 2 * _overall_rms_pp(lead)  # measured 0.083 pp
    assert lead.max_pp.max() < 0.3 and lead.phase_agreement('peak')[0] > 0.9999
    forces = lead.result.traces[3]
    assert np.abs(forces.ours - forces.theirs).max() < 0.1  # RTMJ, RPOST: measured 0.061, 0.077 N


def test_open_to_close_peak_is_one_step_at_the_openers_release():
    c = compare_task('open_to_close', hemi_run('open_to_close', 0.1))
    assert c.switch_ms == (61.0, 63.0)  # the RTMJ force drop: jaw_lab two steps earlier
    assert c.phase_agreement('peak')[1] == pytest.approx(5.31, abs=0.2)
    assert c.muscles[int(np.argmax(np.abs(np.subtract(*c.phase_pct['peak']))))] == 'RGH'
    assert 58.0 < min(t for t in c.rows_over_1pp_ms if t > 10) < 64.0  # nothing over 1 pp before it (after start-up)
    distance, force = replay_excitations('open_to_close', 100)
    assert within(0.027, distance.max(), 0.003) and within(0.011, np.abs(force).max(), 0.005)


def test_clench_windows_agree_in_excitations_and_forces():
    for name, rms, rbite in (('clench_dev15', 0.0115, 0.0029), ('clench_ip', 0.0078, 0.0004)):
        c = compare_task(name, hemi_run(name, 0.25))
        assert within(rms, _overall_rms_pp(c), 0.002), name
        forces = c.result.traces[3]
        assert forces.columns == ('RTMJ', 'RPOST', 'RBITE')
        assert np.abs(forces.ours[:, 2] - forces.theirs[:, 2]).max() < 1.1 * rbite + 1e-3, name
        assert np.abs(forces.ours - forces.theirs).max() < 0.15, name  # measured 0.027 / 0.129 N


def test_capacity_at_ip_matches_artisynths_bisection():
    ours, theirs = capacities(('clench_ip',))['clench_ip']
    assert theirs == pytest.approx(265.82, abs=0.01)
    assert abs(ours - theirs) < 1.0  # measured 265.92 N: within the search resolution


def test_artisynths_own_variants():
    assert variant_behaviour('B_paperscar')['open_to_close'] == pytest.approx(23.94, abs=0.01)  # default mode diverges
    assert variant_behaviour('A_jawhemi')['rest_to_open'] == pytest.approx(10.63, abs=0.01)  # coded scar
    assert variant_behaviour(ANCHOR)['open_to_close'] < 0.7


def test_artisynths_default_mode_co_contracts_at_the_same_tracking():
    """Non-incremental ArtiSynth: REST->OPEN excitations 39 pp RMS from its incremental run, clenches identical."""
    pp = variant_vs_anchor_pp('B_paperscar')
    assert pp['rest_to_open'] == pytest.approx(38.98, abs=0.05) and pp['clench_dev15'] < 0.01
    assert variant_behaviour('B_paperscar')['rest_to_open'] == pytest.approx(variant_behaviour(ANCHOR)['rest_to_open'],
                                                                             abs=0.01)
