"""Agreement with ArtiSynth's recorded runs of the intact jaw, on short windows (the full runs: ``jaw-lab validate``).

Each bound is the figure measured when this test was written (commit message / docs/validation.md)
plus a stated margin of 10 % and a small absolute slack, so a change that worsens the agreement
fails. Correlations are asserted from below the same way.
"""
from __future__ import annotations

import numpy as np
import pytest

from jaw_tasks.app.cli import main
from jaw_tasks.io.artisynth_probes import read_probe_data
from jaw_tasks.validation.compare import (
    Trace,
    agreement,
    best_lag_s,
    correlation,
    distance_rms,
    mean_correlation,
)
from jaw_tasks.validation.runs_forward import hingeopenchew, leftchew
from jaw_tasks.validation.runs_inverse import exciter_matrix, inverse, peak_pattern
from jaw_tasks.validation.runs_passive import incisor_force, stability, stiffness
from jaw_tasks.validation.setups import reference_dir

MARGIN = 1.10  # 10 % on RMS figures


def within(measured: float, value: float, slack: float) -> bool:
    return value <= MARGIN * measured + slack


def test_metrics_on_known_signals():
    t = np.linspace(0.0, 2.0, 201)
    a = np.sin(2 * np.pi * t)
    assert correlation(a, 2 * a + 1) == pytest.approx(1.0)
    assert best_lag_s(t, np.sin(2 * np.pi * (t - 0.05)), a) == pytest.approx(0.05, abs=1e-9)
    trace = Trace('x', 'mm', t, np.column_stack([a + 0.3, a, a]), np.column_stack([a, a, a]), ('x', 'y', 'z'), True)
    assert distance_rms(trace) == pytest.approx(0.3) and agreement(trace)[0].max_abs == pytest.approx(0.3)


def test_exciter_groups_reach_the_right_muscles():
    lines = ('lat', 'rat', 'lam', 'ram', 'lpm', 'rpm', 'rip', 'rsp', 'rmp', 'rad')
    m = exciter_matrix(('bi_my', 'bi_open', 'bi_close', 'bi_at'), lines)
    assert {lines[i] for i in np.flatnonzero(m[:, 0])} == {'lam', 'ram', 'lpm', 'rpm'}
    assert {lines[i] for i in np.flatnonzero(m[:, 1])} == {'lam', 'ram', 'lpm', 'rpm', 'rip', 'rsp', 'rad'}
    assert {lines[i] for i in np.flatnonzero(m[:, 2])} == {'lat', 'rat', 'rmp'}
    assert m[:, 3].sum() == 2.0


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


def test_inverse_tracking_and_excitation_pattern():
    run = inverse(duration_s=0.5)
    assert within(0.026, distance_rms(run.traces[0]), 0.01)  # vs ArtiSynth's incisor: measured 0.026 mm
    excitations = {a.column: a.correlation for a in agreement(run.traces[2])}
    assert min(excitations[m] for m in ('rip', 'ram', 'rpm', 'rgh')) > 0.98  # measured >= 0.997
    peak = peak_pattern(run, 0.5)
    assert peak['rip'][0] == pytest.approx(peak['rip'][1], rel=0.25)  # lateral pterygoid leads in both
    assert max(peak, key=lambda m: peak[m][0]) == 'rip' and max(peak, key=lambda m: peak[m][1]) == 'rip'


def test_validate_refuses_a_non_empty_out(tmp_path, capsys):
    (tmp_path / 'keep.txt').write_text('x')
    assert main(['validate', '--out', str(tmp_path), '--no-explain']) == 2
    assert 'not empty' in capsys.readouterr().err and (tmp_path / 'keep.txt').read_text() == 'x'


@pytest.mark.parametrize('folder, art', [('hingeopenchew', '1hingeopenchew.art'), ('leftchew', 'leftchew.art')])
def test_excitation_inputs_match_the_net_excitations_artisynth_recorded(folder, art):
    """Our reading of the input probes (start, time scale, cubic) against ArtiSynth's own 2-decimal record."""
    from jaw_sim.model import build_model
    from jaw_tasks.io.artisynth_probes import read_probe_definitions
    from jaw_tasks.validation.runs_forward import excitation_inputs, probe_values
    from jaw_tasks.validation.setups import JAW_LARYNX_DEMO
    inputs, ignored = excitation_inputs(folder, art, build_model(JAW_LARYNX_DEMO))
    record = read_probe_data(reference_dir() / folder / 'musclesExcitation.raw')
    names = next(p for p in read_probe_definitions(reference_dir() / folder / art)
                 if p.attached_file == 'musclesExcitation.raw').component_names
    compared = 0
    for j, name in enumerate(names):
        key = {'ram': 'RMY', 'lam': 'LMY'}.get(name, name)
        if key in inputs:
            ours = probe_values(inputs[key], record.times_s)
            assert np.sqrt(np.mean((ours - record.values[:, j]) ** 2)) < 0.015, name  # measured <= 0.0127
            compared += 1
        else:  # hyoid-only muscles (posterior digastric, stylo-, sternohyoid) or an inactive probe
            assert name[1:] in ('pd', 'sh', 'steh') or not record.values[:, j].any(), name
    assert compared == (22 if folder == 'leftchew' else 7) and len(ignored) == 4


def test_report_files_hold_the_measured_agreement(tmp_path):
    """Short windows of two real runs through the report writer; files read back independently."""
    import json
    from functools import partial

    from jaw_tasks.validation.report import write_validation_report
    lines = []
    todo = {'incisorForce': partial(incisor_force, duration_s=0.3), 'inverse': partial(inverse, duration_s=0.3)}
    result = write_validation_report(tmp_path / 'v', progress=lines.append, runs_to_do=todo, explain=False)
    assert [line.split(':')[0] for line in lines] == ['[1/2] incisorForce', '[2/2] inverse']
    numbers = json.loads((tmp_path / 'v' / 'agreement.json').read_text())
    run = {r.name: r for r in result.runs}['incisorForce']
    d = numbers['incisorForce'][run.traces[0].name][-1]
    assert d['column'] == 'distance' and d['rms'] == pytest.approx(distance_rms(run.traces[0]))
    md = result.markdown.read_text()
    assert f'| incisorForce | {distance_rms(run.traces[0]):.2f} |' in md and '| rightchew |' in md
    assert '![incisorForce 0](incisorForce_0.png)' in md and (tmp_path / 'v' / 'incisorForce_0.png').stat().st_size
    assert result.html.read_text().count('data:image/png;base64,') == 4  # incisorForce 1 + inverse 3 traces
    with pytest.raises(FileExistsError, match='not empty'):
        write_validation_report(tmp_path / 'v', runs_to_do=todo)


def test_hinge_and_slide_recovers_our_condyle_slide():
    """The split used to explain incisorForce, checked on our own run, where the condyle is recorded."""
    from jaw_sim.loads import PointLoad
    from jaw_sim.model import build_model
    from jaw_tasks.validation.explanations import hinge_and_slide
    from jaw_tasks.validation.setups import JAW_DEMO, run_forward
    model = build_model(JAW_DEMO)
    incisor, condyle = model.body_points_m[0], model.body_points_m[1]
    run = run_forward(model, 0.6, 1e-3, np.stack([incisor, condyle]),
                      loads=lambda t: [PointLoad(incisor, np.array([0.0, 0.0, -2.0]))])
    d_incisor = 1e3 * (run.points_m[-1, 0] - incisor)
    d_condyle = 1e3 * (run.points_m[-1, 1] - condyle)
    angle, slide = hinge_and_slide(d_incisor[1:])
    assert np.linalg.norm(d_condyle) > 0.5 and angle > 5.0
    assert slide == pytest.approx(np.linalg.norm(d_condyle), abs=1e-3)


def test_static_residual_balances_our_own_run_but_not_artisynths_configuration():
    """The incisorForce gap is in the static forces: our run is in quasi-static balance, ArtiSynth's pose is not."""
    from jaw_tasks.validation.statics import residual_at, static_residual
    ours = incisor_force(duration_s=3.0).traces[0]
    theirs = static_residual(3.0)
    mine = residual_at(ours.ours[int(np.argmin(np.abs(ours.t_s - 3.0)))], theirs.load_N, 3.0)
    assert abs(mine.total[1]) < 0.08 and abs(mine.total[0]) < 0.01  # measured 0.043 N, 0.0058 N m (lag)
    assert theirs.total[1] == pytest.approx(-0.621, abs=0.02)  # measured: 0.62 N left pushing backward
    assert theirs.total[0] == pytest.approx(0.029, abs=0.002)  # and 0.029 N m opening
