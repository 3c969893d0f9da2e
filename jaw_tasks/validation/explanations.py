"""Measurements that explain the gaps between our runs and ArtiSynth's (issue 15, step 5).

Each :class:`Explanation` names a run, a change of set-up or of the comparison, and a metric;
:func:`measure` returns the metric of the run as set up (A) and with the change (B). Nothing here
tunes the model to the data: the changes test hypotheses about the cause of a gap.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from jaw_sim.backward_euler import BackwardEulerSimulator
from jaw_tasks.io.artisynth_probes import ProbeData, read_probe_data
from jaw_tasks.validation import muscle_sides, recorded_drive, runs_forward, runs_inverse, statics
from jaw_tasks.validation.compare import (
    Trace,
    agreement,
    distance_rms,
    mean_correlation,
)
from jaw_tasks.validation.runs_passive import RunResult, incisor_force, stiffness
from jaw_tasks.validation.setups import (
    JAW_DEMO,
    JAW_LARYNX_DEMO,
    reference_dir,
    with_changes,
)
from jaw_tasks.validation.statics import hinge_and_slide


@dataclass(frozen=True)
class Explanation:
    """A hypothesis test on ``run``: ``metric`` in case A (``a``) and in case B (``b``).

    ``a`` and ``b`` receive the run as set up; by default A is its incisor RMS difference.
    """

    run: str
    metric: str
    b_label: str
    b: Callable[[RunResult], float]
    a_label: str = 'as set up'
    a: Callable[[RunResult], float] = lambda run: distance_rms(run.traces[0])
    summary: str = ''


def measure(item: Explanation, run: RunResult) -> tuple[float, float]:
    """(A, B) of an explanation, given the run as set up."""
    return item.a(run), item.b(run)


def _window_rms(run: RunResult, t1_s: float) -> float:
    trace = run.traces[0]
    keep = trace.t_s <= t1_s
    return float(np.sqrt(np.mean(np.sum((trace.ours[keep] - trace.theirs[keep]) ** 2, axis=1))))


def _y_range_ratio(run: RunResult) -> float:
    trace = run.traces[0]
    return float(np.ptp(trace.ours[:, 1]) / np.ptp(trace.theirs[:, 1]))


def _displacement_at(probe: ProbeData, t_s: float, origin: np.ndarray | None = None) -> float:
    value = probe.at(t_s)
    return float(np.linalg.norm(value - (probe.values[0] if origin is None else origin)))


def _leftchew_as_named(metric: Callable[[RunResult], float]) -> Callable[[RunResult], float]:
    def run(_: RunResult) -> float:
        return metric(runs_forward.leftchew(muscle_sides='as_named'))
    return run


def _x_correlation(run: RunResult) -> float:
    return agreement(run.traces[0])[0].correlation


def _forces_r(run: RunResult) -> float:
    return mean_correlation(run.traces[-1], runs_forward.FORCE_RANGE_N)


#: ``hingeopenchew``'s left muscles whose recorded force is 0 N for the whole run, removed (a hypothesis test).
_HINGE_ZERO_FORCE_REMOVED = runs_forward.RecordedDrive(
    runs_forward.AS_RECORDED.closer_tone,
    {**runs_forward.AS_RECORDED.force_scale, **dict.fromkeys(('lip', 'lsp', 'lat', 'lmt', 'lpt', 'ldm', 'lmp'), 0.0)})


@lru_cache(maxsize=2)
def _replay(lateral_pterygoid_scaled: bool = False) -> Trace:
    drive = runs_forward.RecordedDrive(force_scale=runs_forward.AS_RECORDED.force_scale) \
        if lateral_pterygoid_scaled else runs_forward.AS_PROBED
    return runs_inverse.replay(drive=drive)


def _replay_split(which: str, index: int, t_s: float = 0.5) -> float:
    trace = _replay()
    i = int(np.argmin(np.abs(trace.t_s - t_s)))
    return hinge_and_slide((trace.ours if which == 'ours' else trace.theirs)[i, 1:])[index]


def _tone_fit(folder: str, art: str, muscle: str) -> recorded_drive.LineFit:
    return recorded_drive.excitation_offset(folder, art, (muscle,), (0.03, 0.45))[0]


def _gain_fit(muscle: str) -> recorded_drive.LineFit:
    return recorded_drive.active_gain('leftchew', 'leftchew.art', (muscle,), mirrored=True,
                                      tone=runs_forward.AS_RECORDED.closer_tone)[0]


def _lateral_rms(run: RunResult) -> float:
    return agreement(run.traces[0])[0].rms


def _excitation_r(run: RunResult, merge_lateral_pterygoid: bool = False) -> float:
    trace = run.traces[2]
    ours, theirs, columns = trace.ours, trace.theirs, list(trace.columns)
    if merge_lateral_pterygoid:
        i, s = columns.index('rip'), columns.index('rsp')
        keep = [j for j in range(len(columns)) if j != s]
        ours, theirs = ours.copy(), theirs.copy()
        ours[:, i] += ours[:, s]
        theirs[:, i] += theirs[:, s]
        ours, theirs, columns = ours[:, keep], theirs[:, keep], [columns[j] for j in keep]
    return mean_correlation(Trace(trace.name, trace.unit, trace.t_s, ours, theirs, tuple(columns)), 0.01)


def _split_at(run: RunResult, t_s: float, which: str, index: int) -> float:
    trace = run.traces[0]
    i = int(np.argmin(np.abs(trace.t_s - t_s)))
    return hinge_and_slide((trace.ours if which == 'ours' else trace.theirs)[i, 1:])[index]


def _our_residual(run: RunResult, t_s: float, index: int) -> float:
    trace = run.traces[0]
    i = int(np.argmin(np.abs(trace.t_s - t_s)))
    load_N = statics.static_residual(t_s).load_N
    return statics.residual_at(trace.ours[i], load_N, t_s).total[index]


EXPLANATIONS: tuple[Explanation, ...] = (
    Explanation('inverse', 'mean excitation correlation', 'lateral pterygoid parts summed (rip + rsp)',
                lambda run: _excitation_r(run, True), a=_excitation_r,
                summary="tracking agrees to 0.03 mm; ArtiSynth's lp exciter drives both lateral pterygoid parts, "
                        'our per-muscle QP uses the inferior part alone: summed, the patterns agree; its computed '
                        "excitations replayed open-loop follow its incisor path when stepped as ArtiSynth's JawDemo "
                        'was (BackwardEuler), not with our own step'),
    Explanation('incisorForce', 'incisor RMS mm', 'first 0.1 s only (load < 0.12 N, gravity release)',
                lambda run: _window_rms(run, 0.1)),
    Explanation('incisorForce', 'y range, ours / ArtiSynth', 'ours', _y_range_ratio, 'ArtiSynth', lambda run: 1.0),
    Explanation('incisorForce', 'condylar slide along the 40 deg plane at 5 s, mm (from the incisor path)', 'ours',
                lambda run: _split_at(run, 5.0, 'ours', 1), 'ArtiSynth', lambda run: _split_at(run, 5.0, 'theirs', 1)),
    Explanation('incisorForce', 'jaw rotation at 5 s, deg (from the incisor path)', 'ours',
                lambda run: _split_at(run, 5.0, 'ours', 0), 'ArtiSynth', lambda run: _split_at(run, 5.0, 'theirs', 0)),
    Explanation('incisorForce', 'backward slide force our model leaves unbalanced at 3 s, N (quasi-static)',
                "at ArtiSynth's recorded configuration", lambda run: -statics.static_residual(3.0).total[1],
                'at our own configuration', lambda run: -_our_residual(run, 3.0, 1)),
    Explanation('incisorForce', 'opening moment our model leaves unbalanced at 3 s, N m (quasi-static)',
                "at ArtiSynth's recorded configuration", lambda run: statics.static_residual(3.0).total[0],
                'at our own configuration', lambda run: _our_residual(run, 3.0, 0)),
    Explanation('incisorForce', "ArtiSynth's inverse excitations replayed open-loop on our JawDemo model (no load): "
                                'condylar slide at peak opening (0.5 s), mm', 'ours',
                lambda run: _replay_split('ours', 1), 'ArtiSynth', lambda run: _replay_split('theirs', 1),
                summary="cause found: the record was stepped with ArtiSynth's BackwardEuler, whose velocity "
                        'projection after the unconstrained implicit step leaves a net force no recorded column '
                        "shows; ArtiSynth's own rerun with ConstrainedBackwardEuler agrees with jaw_lab's step, and "
                        "jaw_lab's BackwardEuler-compatible step (jaw_sim.backward_euler) reproduces the record "
                        '(findings above). The measurements below (static residual at its configurations, the '
                        'inverse replay) are what that integrator difference looks like at ArtiSynth\'s poses.'),
    Explanation('inverse', "ArtiSynth's inverse excitations replayed open-loop on our JawDemo model: incisor RMS vs "
                           "its actual path, mm", "ArtiSynth's BackwardEuler step (jaw_sim.backward_euler)",
                lambda run: distance_rms(runs_inverse.replay(stepper=BackwardEulerSimulator)),
                "jaw_lab's step", lambda run: distance_rms(_replay())),
    Explanation('incisorForce', 'the same replay: jaw rotation at peak opening (0.5 s), deg', 'ours',
                lambda run: _replay_split('ours', 0), 'ArtiSynth', lambda run: _replay_split('theirs', 0)),
    Explanation('incisorForce', "the same replay: incisor RMS vs ArtiSynth's actual path, mm",
                "lateral pterygoids x 0.745 / 0.59 (the JawLarynxDemo runs' drive)",
                lambda run: distance_rms(_replay(True)), "JawModel.java's forces",
                lambda run: distance_rms(_replay())),
    Explanation('incisorForce', 'incisor RMS mm', 'muscle and frame damping as JawLarynxDemo (1; 20, 2e-4)',
                lambda run: distance_rms(incisor_force(with_changes(
                    JAW_DEMO, muscle_damping_Ns_per_m=1.0, frame_damping_Ns_per_m=20.0,
                    frame_damping_Nms_per_rad=2e-4)).traces[0])),
    Explanation('stiffness', 'incisor RMS mm', 'without the one-sided bite planes',
                lambda run: distance_rms(stiffness(with_changes(JAW_DEMO, bite_planes=())).traces[0]),
                summary="cause found, as incisorForce: ArtiSynth's BackwardEuler integrator (findings above; "
                        'the old record also differs from its own rerun in the first and last cubic segments); '
                        'the one-sided bite planes are needed'),
    Explanation('stability', 'incisor drop in the first 10 ms, mm', 'ArtiSynth stability run',
                lambda run: _displacement_at(read_probe_data(reference_dir() / 'stability/pos.txt'), 0.01),
                'ArtiSynth JawDemo incisorForce run',
                lambda run: _displacement_at(read_probe_data(reference_dir() / 'incisorForce/incDisp.raw'), 0.01,
                                             np.zeros(3)),
                summary="an older model: released at IP its incisor moves 2.37 mm in 10 ms (JawDemo's 0.58 mm, "
                        'ours 0.58) and rests 8 mm further forward; its parameters are not in the repository'),
    Explanation('hingeopenchew', 'incisor RMS mm', 'driven as the input probes alone say (no closer tone)',
                lambda run: distance_rms(runs_forward.forward_run(
                    'hingeopenchew', '1hingeopenchew.art', JAW_LARYNX_DEMO, drive=runs_forward.AS_PROBED).traces[0]),
                summary="ArtiSynth's recorded closer forces need a tone of 0.001 on top of the probes "
                        '(rat rmt rpt rdm fitted e = 0.00099-0.00101 on its own pose; invisible in its 2-decimal '
                        'excitation record): without it 2.37 mm. Its dynamic hyoid moves up to 8 mm, ours is '
                        'fixed: moving it along the recorded path leaves 1.18 mm; lateral walls needed. Its record '
                        'has 0 N all run for seven left muscles (lip lsp lat lmt lpt ldm lmp) although its left '
                        'condyle moves < 0.9 mm: removed in ours the jaw leaves its left joint, so those zeros '
                        'are not forces that acted'),
    Explanation('hingeopenchew', "rat (no input): excitation that fits ArtiSynth's recorded force on its own pose",
                'used (AS_RECORDED closer tone)', lambda run: runs_forward.AS_RECORDED.closer_tone,
                'fitted, 0.03-0.45 s', lambda run: _tone_fit('hingeopenchew', '1hingeopenchew.art', 'rat').value),
    Explanation('hingeopenchew', "rat: recorded force vs our law on ArtiSynth's pose, RMS N", 'with the fitted tone',
                lambda run: _tone_fit('hingeopenchew', '1hingeopenchew.art', 'rat').rms_after_N, 'inputs only',
                lambda run: _tone_fit('hingeopenchew', '1hingeopenchew.art', 'rat').rms_before_N),
    Explanation('hingeopenchew', 'incisor RMS mm', "hyoid moved along ArtiSynth's recorded path (translation)",
                lambda run: distance_rms(runs_forward.forward_run(
                    'hingeopenchew', '1hingeopenchew.art', JAW_LARYNX_DEMO, hyoid='recorded').traces[0])),
    Explanation('hingeopenchew', 'incisor RMS mm', 'left muscles whose recorded force is 0 all run removed '
                                                   '(lip lsp lat lmt lpt ldm lmp)',
                lambda run: distance_rms(runs_forward.forward_run(
                    'hingeopenchew', '1hingeopenchew.art', JAW_LARYNX_DEMO,
                    drive=_HINGE_ZERO_FORCE_REMOVED).traces[0])),
    Explanation('hingeopenchew', 'incisor RMS mm', 'my exciter drives the anterior mylohyoid only',
                lambda run: distance_rms(runs_forward.forward_run(
                    'hingeopenchew', '1hingeopenchew.art', JAW_LARYNX_DEMO, rmy_parts='anterior').traces[0])),
    Explanation('hingeopenchew', 'incisor RMS mm', 'without the lateral walls',
                lambda run: distance_rms(runs_forward.hingeopenchew(
                    with_changes(JAW_LARYNX_DEMO, lateral_walls=())).traces[0])),
    Explanation('leftchew', 'incisor RMS mm', "muscles driven as ArtiSynth's probes name them",
                _leftchew_as_named(lambda run: distance_rms(run.traces[0])),
                summary='the recorded run behaves as if its r-named muscles were on the +x side: its passive '
                        'forces on its own recorded pose fit our mirrored lines (0.12 vs 0.28 N), and so does '
                        'its lateral excursion; driven as named, x runs the other way (x correlation -0.96). '
                        "ArtiSynth's recorded forces also say how it drove them: the closer tone 0.001 and lateral "
                        'pterygoids giving 0.745 (inferior) and 0.59 (superior) of our force per excitation; '
                        'without them 4.66 mm. The fixed hyoid costs 0.7 mm of the vertical error'),
    Explanation('leftchew', 'incisor RMS mm', 'driven as the input probes alone say (no tone, JawModel.java forces)',
                lambda run: distance_rms(runs_forward.leftchew(drive=runs_forward.AS_PROBED).traces[0])),
    Explanation('leftchew', "inferior lateral pterygoid (rip): recorded / our active force on ArtiSynth's pose",
                'used (AS_RECORDED force scale)', lambda run: runs_forward.AS_RECORDED.force_scale['ip'],
                'fitted', lambda run: _gain_fit('rip').value),
    Explanation('leftchew', "inferior lateral pterygoid (rip): recorded force vs our law on ArtiSynth's pose, RMS N",
                'with the fitted gain', lambda run: _gain_fit('rip').rms_after_N, 'JawModel.java force',
                lambda run: _gain_fit('rip').rms_before_N),
    Explanation('leftchew', "superior lateral pterygoid (rsp): recorded / our active force on ArtiSynth's pose",
                'used (AS_RECORDED force scale)', lambda run: runs_forward.AS_RECORDED.force_scale['sp'],
                'fitted', lambda run: _gain_fit('rsp').value),
    Explanation('leftchew', "superior lateral pterygoid (rsp): recorded force vs our law on ArtiSynth's pose, RMS N",
                'with the fitted gain', lambda run: _gain_fit('rsp').rms_after_N, 'JawModel.java force',
                lambda run: _gain_fit('rsp').rms_before_N),
    Explanation('leftchew', "passive closer forces (rmt rpt rdm lmt lpt, 0.3-0.55 s) vs our law on ArtiSynth's "
                            'recorded pose, RMS N', 'our line on the other side (mirrored)',
                lambda run: muscle_sides.side_test('leftchew', 'leftchew.art').rms_mirrored_N, 'as named',
                lambda run: muscle_sides.side_test('leftchew', 'leftchew.art').rms_as_named_N),
    Explanation('leftchew', 'lateral (x) correlation', "muscles driven as ArtiSynth's probes name them",
                _leftchew_as_named(_x_correlation), a=_x_correlation),
    Explanation('leftchew', 'lateral (x) RMS mm', "muscles driven as ArtiSynth's probes name them",
                _leftchew_as_named(_lateral_rms), a=_lateral_rms),
    Explanation('leftchew', 'muscle force correlation', "muscles driven as ArtiSynth's probes name them",
                _leftchew_as_named(_forces_r), a=_forces_r),
    Explanation('leftchew', 'vertical (z) RMS mm', "hyoid moved along ArtiSynth's recorded path (translation)",
                lambda run: agreement(runs_forward.forward_run(
                    'leftchew', 'leftchew.art', JAW_LARYNX_DEMO, hyoid='recorded', muscle_sides='mirrored',
                ).traces[0])[2].rms,
                a=lambda run: agreement(run.traces[0])[2].rms),
)
